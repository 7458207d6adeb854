"""What every coarticulation model's trajectory goes through before it is shown.

:func:`shown_trajectory` runs a model and applies, in order, the German rounding lead
(:mod:`festvis.coarticulation.rounding`) and the kinematic limits
(:mod:`festvis.coarticulation.kinematics`). :func:`festvis.curves.compute_curves`,
``compare`` (against a reference) and ``fit`` all call it, so that a model is
written, rendered, compared and fitted as the same motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any, Literal

import numpy as np

from ..errors import UsageError
from ..parameters import PARAMS
from ..segments import PAUSE, Segment, Utterance
from .kinematics import DEFAULT_KINEMATICS, KinematicLimits, limit_trajectory
from .rounding import lead_seconds, limit_rounding_lead

#: Seconds of the utterance on each side of the frames a counterfactual (minimal-pair)
#: trajectory replaces that go into computing it. Every built-in model's influence
#: dies out well within that: Cohen-Massaro dominance decays exponentially over tens
#: of ms, a cubic spline's by a factor of about 0.27 per key frame (~80 ms apart).
COUNTERFACTUAL_CONTEXT_S = 1.5


def shown_trajectory(coart: Any, utt: Utterance, targets: Sequence, times: np.ndarray,
                     head: Any, viseme_map: Any, fps: float, *,
                     kinematics: KinematicLimits | None = DEFAULT_KINEMATICS,
                     rounding_lead: float | Literal["map"] | None = "map") -> np.ndarray:
    """The model's alpha at ``times`` (s) as festvis shows it.

    Parameters
    ----------
    coart
        The coarticulation model (``trajectory(segments, targets, times)``).
    utt
        The canonical utterance; ``targets`` its key frames (at ``fps``, with
        ``viseme_map`` and ``head``, which also place the key frames of the
        unrounded counterpart words of the rounding lead).
    times
        Strictly increasing times in seconds.
    kinematics, rounding_lead
        The post-steps (``None``: off), as for :func:`festvis.curves.compute_curves`;
        ``rounding_lead="map"`` takes the lead of ``viseme_map``
        (``context.rounding_lead_ms``, :func:`festvis.coarticulation.rounding.lead_seconds`).

    Raises
    ------
    UsageError
        If the model returns anything but finite (T, 6) values.
    """
    from ..visemes import load_viseme_map, select_targets

    if rounding_lead == "map":
        rounding_lead = lead_seconds(load_viseme_map(viseme_map).context.rounding_lead_ms)
    name = getattr(coart, "name", type(coart).__name__)

    def trajectory(grid: np.ndarray, segments: Sequence[Segment] = utt.segments,
                   keys: Sequence = targets) -> np.ndarray:
        out = np.asarray(coart.trajectory(segments, keys, grid), dtype=float)
        if out.shape != (len(grid), len(PARAMS)) or not np.all(np.isfinite(out)):
            raise UsageError(f"coarticulation model {name!r} returned an invalid trajectory "
                             f"(shape {out.shape}, expected {(len(grid), len(PARAMS))}, "
                             "finite values)")
        return out

    def counterfactual(grid: np.ndarray, segs: Sequence[Segment],
                       window: np.ndarray) -> np.ndarray:
        # The minimal-pair word around the window only: its segments within
        # COUNTERFACTUAL_CONTEXT_S of it, after a pause from 0 (the time axis stays).
        at = grid[window]
        lo, hi = at[0] - COUNTERFACTUAL_CONTEXT_S, at[-1] + COUNTERFACTUAL_CONTEXT_S
        near = [s for s in segs if s.end > lo and s.start < hi] or list(segs)
        if near[0].start > 0:
            near.insert(0, Segment(label=PAUSE, start=0.0, end=near[0].start, phone=PAUSE))
        keys = select_targets(replace(utt, segments=near), viseme_map, fps, head)
        return trajectory(at, near, keys)

    def shown(grid: np.ndarray) -> np.ndarray:
        out = trajectory(grid)
        if rounding_lead is None:
            return out
        return limit_rounding_lead(out, grid, utt.segments,
                                   lambda segs, window: counterfactual(grid, segs, window),
                                   rounding_lead)

    t = np.asarray(times, dtype=float)
    if kinematics is None or len(t) < 2 or np.any(np.diff(t) <= 0):
        return shown(t)
    return limit_trajectory(shown, t, head, targets, kinematics, end=utt.duration)


__all__ = ["shown_trajectory"]
