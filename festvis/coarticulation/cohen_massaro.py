"""``cohen-massaro``: dominance functions (Cohen and Massaro 1993).

Every target :math:`s` (a key frame or held span of the viseme selection) has,
for each articulatory parameter :math:`p`, a target value :math:`T_{sp}` (the
corpus viseme's alpha) and a *dominance function*

.. math:: D_{sp}(\\tau) = a_{sp}\\, \\exp\\left(-\\theta_{sp}^{\\pm} |\\tau|^{c_{sp}}\\right),

where :math:`\\tau` (s) is the signed time from the target's key span
:math:`[t_s, e_s]` (:math:`\\tau = t - t_s < 0` before it, where the
*anticipatory* rate :math:`\\theta^-` applies; :math:`\\tau = t - e_s > 0` after
it, with the *carry-over* rate :math:`\\theta^+`; :math:`\\tau = 0` within a
hold). The trajectory is the dominance-weighted mean of the targets

.. math:: F_p(t) = \\frac{\\sum_s D_{sp}(t)\\, T_{sp}}{\\sum_s D_{sp}(t)}.

It is a convex combination of the targets at every time, so it never leaves
their range (no overshoot), and it need not reach a target: a target is met
only where its dominance outweighs its neighbours' (so bilabials get a large
:math:`a` on the lip parameters, and /h/ a small one so that it takes its
context's shape). The coefficients :math:`a, \\theta^-, \\theta^+, c` are given
per phone class and per parameter in a TOML table
(``viseme_maps/coarticulation/cohen-massaro.toml``, units there).

Negligible tails are cut so that the cost grows linearly with the utterance:
each dominance is lowered by a small absolute amount :math:`\\varepsilon = e^{-L}`
(``cutoff`` = :math:`L`, in units of the vowels' magnitude :math:`a = 1`),

.. math:: \\tilde D = \\max\\left(0,\\ a e^{-\\theta|\\tau|^c} - \\varepsilon\\right),

which differs from :math:`D` by at most :math:`\\varepsilon` and reaches zero
continuously at :math:`|\\tau| = (\\ln(a/\\varepsilon)/\\theta)^{1/c}`, so each target
only touches the frames within that window (strong targets get wider windows).
The cut tails are replaced by a background of the same small weight
:math:`\\varepsilon` that holds the straight line :math:`B(t)` between
consecutive key frames,

.. math:: F_p(t) = \\frac{\\sum_s \\tilde D_{sp}(t) T_{sp} + \\varepsilon B_p(t)}
                      {\\sum_s \\tilde D_{sp}(t) + \\varepsilon},

so the weighted mean is defined everywhere (also far from every target, e.g.
in a very long segment, where the mouth then moves smoothly along the line);
every term is continuous, so the trajectory is, and it is still a convex
combination of the targets.

References
----------
Cohen, M. M. and Massaro, D. W. (1993). Modeling coarticulation in synthetic
visual speech. In N. M. Thalmann and D. Thalmann (eds.), *Models and Techniques
in Computer Animation*, pp. 139-156. Springer, Tokyo.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UsageError
from ._params import ClassTable, read_table
from .base import CoarticulationModel, target_spans

KEYS = ("a", "theta_anticipatory", "theta_carryover", "c")
#: Bounds of the coefficients for fitting: a (dimensionless), theta (s^-c), c.
BOUNDS = {"a": (1e-3, 1e3), "theta_anticipatory": (0.5, 500.0),
          "theta_carryover": (0.5, 500.0), "c": (0.5, 3.0)}


#: Targets evaluated together (bounds the temporary arrays; see dominance_average).
BLOCK = 256


def _pairs(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All (time index, target index) pairs with ``lo[k] <= j < hi[k]``, grouped by target."""
    counts = np.maximum(hi - lo, 0)
    total = int(counts.sum())
    k = np.repeat(np.arange(len(lo)), counts)
    starts = np.cumsum(counts) - counts
    j = np.arange(total) - np.repeat(starts - lo, counts)
    return j, k


@dataclass(frozen=True)
class _Dominance:
    """The targets' dominance functions over sorted times, evaluated a block at a time.

    Attributes
    ----------
    times
        Sorted times (s), ``(T,)``.
    t0, t1
        Each target's key span (s), ``(K,)``.
    a, theta_ant, theta_car, c
        Dominance coefficients, ``(K, P)``.
    eps
        :math:`e^{-L}`, subtracted from every dominance (so tails end at 0).
    shift
        ``(K, P)`` seconds added to each key span, or None.
    lo, hi
        ``(K,)`` the range of time indices each target's dominance reaches.
    """

    times: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    a: np.ndarray
    theta_ant: np.ndarray
    theta_car: np.ndarray
    c: np.ndarray
    eps: float
    shift: np.ndarray | None
    lo: np.ndarray
    hi: np.ndarray

    def block_pairs(self, b0: int, b1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Pairs and dominance of targets b0..b1-1 (local time indices from their first).

        Returns
        -------
        jl, k, d, first
            Local time index (from ``first``) and target of each pair, and its dominance
            ``(pairs, P)``.
        """
        lo, hi = self.lo, self.hi
        j, k = _pairs(lo[b0:b1], hi[b0:b1])
        k = k + b0
        t = self.times[j][:, None]
        begin, finish = self.t0[k][:, None], self.t1[k][:, None]
        if self.shift is not None:
            begin, finish = begin + self.shift[k], finish + self.shift[k]
        before = t < begin
        tau = np.where(before, begin - t, np.maximum(t - finish, 0.0))
        theta = np.where(before, self.theta_ant[k], self.theta_car[k])
        d = np.maximum(self.a[k] * np.exp(-theta * tau ** self.c[k]) - self.eps, 0.0)
        first = int(lo[b0:b1].min()) if b1 > b0 else 0
        return j - first, k, d, first


def _scatter(out: np.ndarray, first: int, jl: np.ndarray, w: np.ndarray) -> None:
    """Add each pair's ``w`` (pairs, P) into ``out`` at row ``first + jl`` (summed per row)."""
    if not len(jl):
        return
    n = int(jl.max()) + 1
    for p in range(out.shape[1]):
        out[first:first + n, p] += np.bincount(jl, weights=w[:, p], minlength=n)


def dominance_average(times: np.ndarray, t0: np.ndarray, t1: np.ndarray, values: np.ndarray,
                      a: np.ndarray, theta_ant: np.ndarray, theta_car: np.ndarray,
                      c: np.ndarray, cutoff: float,
                      background: np.ndarray | None = None, shift: np.ndarray | None = None,
                      resistance: np.ndarray | None = None) -> np.ndarray:
    """Dominance-weighted mean of targets at sorted ``times`` (the model's core).

    Parameters
    ----------
    times
        Sorted times (s), shape ``(T,)``.
    t0, t1
        Start and end of each target's key span (s), shape ``(K,)``.
    values, a, theta_ant, theta_car, c
        Target values and dominance coefficients, shape ``(K, P)``.
    cutoff
        :math:`L`: dominance tails are cut where they fall below :math:`e^{-L}`
        (absolute, dominance units).
    background
        ``(T, P)`` values held with weight :math:`e^{-L}` (so that the mean is
        defined where no dominance reaches); ``None``: none.
    shift
        ``(K, P)`` seconds added to each key span (``cosi``); ``None``: 0.
    resistance
        ``(K, P)`` resistance in [0, 1) (``cosi``); ``None``: 0.

    Returns
    -------
    ndarray, shape (T, P)
    """
    T, P = len(times), values.shape[1]
    eps = np.exp(-cutoff)
    level = np.log(np.maximum(a, eps) / eps)  # ln(a / eps) >= 0
    with np.errstate(divide="ignore", over="ignore"):
        wa = np.max((level / theta_ant) ** (1.0 / c), axis=1)
        wc = np.max((level / theta_car) ** (1.0 / c), axis=1)
    s_lo = np.zeros(len(t0)) if shift is None else np.min(shift, axis=1)
    s_hi = np.zeros(len(t0)) if shift is None else np.max(shift, axis=1)
    lo = np.searchsorted(times, t0 + s_lo - wa, side="left")
    hi = np.searchsorted(times, t1 + s_hi + wc, side="right")
    num = np.zeros((T, P))
    den = np.zeros((T, P))
    use_res = resistance is not None and bool(np.any(resistance > 0))
    dom = _Dominance(times, t0, t1, a, theta_ant, theta_car, c, eps, shift, lo, hi)

    # Targets are processed in blocks so that the working set stays small and the cost
    # per target is the same for any length of utterance.
    blocks = [(b, min(b + BLOCK, len(t0))) for b in range(0, len(t0), BLOCK)]
    if use_res:
        # R = rho * (normalised dominance shape); each dominance * prod over the others (1 - R)
        total = np.zeros((T, P))
        for b0, b1 in blocks:
            jl, k, d, first = dom.block_pairs(b0, b1)
            _scatter(total, first, jl, np.log1p(-resistance[k] * d / np.maximum(a[k] - eps,
                                                                               1e-300)))
    for b0, b1 in blocks:
        jl, k, d, first = dom.block_pairs(b0, b1)
        if use_res:
            log_keep = np.log1p(-resistance[k] * d / np.maximum(a[k] - eps, 1e-300))
            d = d * np.exp(total[jl + first] - log_keep)
        _scatter(num, first, jl, d * values[k])
        _scatter(den, first, jl, d)
    if background is not None:
        num += eps * background
        den += eps
    return num / den


class CohenMassaroModel(CoarticulationModel):
    """Cohen-Massaro dominance model.

    Parameters
    ----------
    params
        Coefficient table: the name of a table in ``viseme_maps/coarticulation/``
        (default ``"cohen-massaro"``), a path to such a TOML file, or a dict in
        the same layout (``{"classes": {...}, "dominance": {...}}``).
    cutoff
        :math:`L`: a dominance function is cut where it falls below :math:`e^{-L}`
        (default 8: 0.03 % of a vowel's peak dominance).
    """

    name = "cohen-massaro"
    section = "dominance"
    keys = KEYS
    bounds = BOUNDS

    def __init__(self, params: str | Path | dict[str, Any] = "cohen-massaro",
                 cutoff: float = 8.0) -> None:
        self.params = params
        self.cutoff = cutoff
        self._validate()

    def _validate(self) -> None:
        if not (isinstance(self.cutoff, int | float) and 0 < self.cutoff <= 50):
            raise UsageError(f"cohen-massaro cutoff must be in (0, 50], not {self.cutoff!r}")
        raw, source = read_table(self.params)
        self._table = ClassTable.parse(raw, self.section, self.keys, source)
        for name in self._table.order:
            co = self._table.coef[name]
            for key, (low, high) in self.bounds.items():
                if np.any(co[key] < low) or np.any(co[key] > high):
                    raise UsageError(f"{source}: [{self.section}.{name}] {key} must be within "
                                     f"[{low}, {high}], not {co[key].tolist()}")

    # flat vector ---------------------------------------------------------
    def vector_names(self) -> list[str]:
        """``"<class>.<coefficient>.<parameter>"``, e.g. ``"bilabial.a.lips1"``."""
        return self._table.vector_names()

    def get_vector(self) -> np.ndarray:
        return self._table.get_vector()

    def set_vector(self, vector) -> CohenMassaroModel:
        lo, hi = self.vector_bounds()
        v = np.asarray(vector, dtype=float).reshape(-1)
        if v.shape == lo.shape and (np.any(v < lo) or np.any(v > hi)):
            bad = [n for n, x, a, b in zip(self.vector_names(), v, lo, hi, strict=True)
                   if not a <= x <= b]
            raise UsageError(f"parameters out of bounds: {', '.join(bad[:5])}")
        self._table.set_vector(v)
        self.params = self._table.to_dict(self.section)
        return self

    def vector_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self._table.order)
        lo = np.concatenate([np.full(6, self.bounds[k][0]) for _ in range(n) for k in self.keys])
        hi = np.concatenate([np.full(6, self.bounds[k][1]) for _ in range(n) for k in self.keys])
        return lo, hi

    def class_of(self, target) -> str:
        """The phone class whose coefficients a target uses."""
        return self._table.class_of(target)

    # work ------------------------------------------------------------------
    def _trajectory(self, segments, targets, times):
        from .base import keyframe_knots

        targets = sorted(targets, key=lambda t: t.time)
        co = self._table.per_target(targets)
        t0, t1 = target_spans(targets)
        values = np.array([t.alpha for t in targets], dtype=float)
        x, y = keyframe_knots(targets)
        background = np.column_stack([np.interp(times, x, y[:, p]) for p in range(y.shape[1])])
        return dominance_average(times, t0, t1, values, co["a"], co["theta_anticipatory"],
                                 co["theta_carryover"], co["c"], float(self.cutoff), background,
                                 shift=co.get("shift"), resistance=co.get("resistance"))
