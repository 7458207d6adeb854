"""``ohman``: vowel-to-vowel movement with consonant gestures superimposed (Öhman 1967).

Öhman's numerical model of coarticulation treats a VCV utterance as a slow
diphthong-like movement from vowel to vowel on which the consonant's gesture is
superimposed. Per articulatory parameter :math:`p`:

.. math:: x_p(t) = v_p(t) + k(t)\\, w_{p}\\, \\bigl(c_p - v_p(t)\\bigr),

where :math:`v(t)` is the vowel track (here: shape-preserving PCHIP through the
key frames of the vowels, diphthong parts and pauses), :math:`c` the consonant
target (its corpus viseme), :math:`w_p \\in [0, 1]` the consonant's
*coarticulation function* (1 on the articulators that make its constriction --
lips for /p b m/ -- small on those it leaves free, which therefore follow the
vowels) and :math:`k(t) \\in [0, 1]` its time course: 1 over the consonant's key
span, rising and falling as raised cosines over ``rise`` seconds before and
``fall`` seconds after it. Consonants are applied one after the other in time
order, each to the result of the previous ones,

.. math:: x^{(s)} = x^{(s-1)} + k_s(t)\\, w_s \\odot (c_s - x^{(s-1)}),

and a consonant's rise (fall) is shortened so that it does not reach into the
key span of the consonant before (after) it, nor back (on) past the key frame of
the nearest vowel or pause before (after) it; thus within a cluster each
consonant still reaches :math:`w_s` of its own target, the lips close fully
for a bilabial (:math:`w = 1`) over its whole key span (the viseme map holds
p, b, m over the occlusion), and a vowel between two consonants still reaches
its target at its key frame instead of being covered by their overlapping
gestures. Every step is a convex combination, so the
result stays within the range of the targets; :math:`k` is continuous, so the
trajectory is. Each gesture touches only the frames within its ramps: the cost
is linear in the length of the utterance. Coefficients per phone class and
parameter: ``viseme_maps/coarticulation/ohman.toml``.

References
----------
Öhman, S. E. G. (1967). Numerical model of coarticulation. *Journal of the
Acoustical Society of America* 41(2), 310-320.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UsageError
from ._params import ClassTable, read_table
from .base import CoarticulationModel, keyframe_knots

KEYS = ("w",)
MIN_RAMP = 1e-3  # s: a ramp never shorter than this, so k(t) stays continuous


def _ramp(x: np.ndarray) -> np.ndarray:
    """Raised cosine from 0 (x <= 0) to 1 (x >= 1)."""
    x = np.clip(x, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


class OhmanModel(CoarticulationModel):
    """Öhman's vowel-to-vowel model with consonant gestures.

    Parameters
    ----------
    params
        Coefficient table (name in ``viseme_maps/coarticulation/``, path, or dict
        ``{"classes": ..., "gesture": {class: {"w": ...}}}``); default ``"ohman"``.
    rise
        Duration (s) of a consonant gesture's onset before its key span.
    fall
        Duration (s) of its release after the key span.
    """

    name = "ohman"
    section = "gesture"

    def __init__(self, params: str | Path | dict[str, Any] = "ohman", rise: float = 0.12,
                 fall: float = 0.10) -> None:
        self.params = params
        self.rise = rise
        self.fall = fall
        self._validate()

    def _validate(self) -> None:
        for key in ("rise", "fall"):
            value = getattr(self, key)
            if not (isinstance(value, int | float) and MIN_RAMP <= value <= 2.0):
                raise UsageError(f"ohman {key} must be between {MIN_RAMP} and 2 s, "
                                 f"not {value!r}")
        raw, source = read_table(self.params)
        self._table = ClassTable.parse(raw, self.section, KEYS, source)
        for name in self._table.order:
            w = self._table.coef[name]["w"]
            if np.any(w < 0) or np.any(w > 1):
                raise UsageError(f"{source}: [{self.section}.{name}] w must be within [0, 1]")

    def vector_names(self) -> list[str]:
        return self._table.vector_names()

    def get_vector(self) -> np.ndarray:
        return self._table.get_vector()

    def set_vector(self, vector) -> OhmanModel:
        v = np.asarray(vector, dtype=float).reshape(-1)
        if np.any(v < 0) or np.any(v > 1):
            raise UsageError("ohman weights must be within [0, 1]")
        self._table.set_vector(v)
        self.params = self._table.to_dict(self.section)
        return self

    def vector_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.vector_names())
        return np.zeros(n), np.ones(n)

    def _trajectory(self, segments, targets, times):
        from scipy.interpolate import PchipInterpolator

        targets = sorted(targets, key=lambda t: t.time)
        cons = [t for t in targets if t.role == "consonant"]
        carriers = [t for t in targets if t.role != "consonant"] or targets
        x, y = keyframe_knots(carriers)
        if len(x) == 1:
            out = np.repeat(y, len(times), axis=0)
        else:
            out = PchipInterpolator(x, y, axis=0, extrapolate=False)(np.clip(times, x[0], x[-1]))
        if not cons:
            return out
        w = self._table.per_target(cons)["w"]
        t0 = np.array([t.time for t in cons])
        t1 = np.array([t.end for t in cons])
        # key frames of the vowel track: a gesture ramps up from the carrier before
        # it and back down to the carrier after it, not past them
        track = [t for t in targets if t.role != "consonant"]
        c_end = np.sort([t.end for t in track])
        c_start = np.sort([t.time for t in track])
        for i, tgt in enumerate(cons):
            start = t0[i] - self.rise
            if i > 0:
                start = max(start, t1[i - 1])
            k = int(np.searchsorted(c_end, t0[i], side="right"))
            if k > 0:
                start = max(start, c_end[k - 1])
            start = min(start, t0[i] - MIN_RAMP)
            stop = t1[i] + self.fall
            if i + 1 < len(cons):
                stop = min(stop, t0[i + 1])
            k = int(np.searchsorted(c_start, t1[i], side="left"))
            if k < len(c_start):
                stop = min(stop, c_start[k])
            stop = max(stop, t1[i] + MIN_RAMP)
            lo = int(np.searchsorted(times, start, side="left"))
            hi = int(np.searchsorted(times, stop, side="right"))
            if hi <= lo:
                continue
            tt = times[lo:hi]
            k = np.where(tt < t0[i], _ramp((tt - start) / (t0[i] - start)),
                         np.where(tt > t1[i], 1.0 - _ramp((tt - t1[i]) / (stop - t1[i])), 1.0))
            seg = out[lo:hi]
            out[lo:hi] = seg + (k[:, None] * w[i]) * (np.asarray(tgt.alpha) - seg)
        return out
