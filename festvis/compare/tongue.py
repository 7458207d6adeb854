"""Tongue measures of a compared trajectory: the tip at the ridge, and the tongue's smoothness.

For every alveolar consonant (``t d n l s z ts``: the tip at the alveolar ridge, see
:mod:`festvis.tongue`) the smallest gap between the tongue tip and the ridge within the
segment (mm, from the head's tongue rig, :func:`festvis.model.tongue_rig.tip_ridge_gap_mm`),
reached when it is at most :data:`TIP_CONTACT_MM`, and whether that holds on a video frame;
a head without a tongue rig has no ridge to measure against (no such rows). For each tongue
channel its RMS jerk and largest step between video frames, as for the lip measures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ..segments import Segment
from ..tongue import CHANNELS
from . import metrics
from .events import Event
from .metrics import EventResult, Smoothness

#: Canonical phones whose tip target is the alveolar ridge.
ALVEOLAR = ("t", "d", "n", "l", "s", "z", "ts")
#: The tip is at the ridge when it is at most this far below it (mm).
TIP_CONTACT_MM = 1.0


def alveolar_events(segments: Sequence[Segment]) -> list[Event]:
    """An ``"alveolar"`` event per alveolar segment (windows as in :mod:`.events`)."""
    segs = list(segments)
    out = []
    for i, s in enumerate(segs):
        if s.phone not in ALVEOLAR or s.end <= s.start:
            continue
        prev_mid = 0.5 * (segs[i - 1].start + segs[i - 1].end) if i else s.start
        next_mid = 0.5 * (segs[i + 1].start + segs[i + 1].end) if i + 1 < len(segs) else s.end
        out.append(Event("alveolar", i, str(s.phone), s.start, s.end, prev_mid, next_mid))
    return out


def tip_contact(times: np.ndarray, gap_mm: np.ndarray, events: Sequence[Event],
                video_times: np.ndarray, video_gap_mm: np.ndarray) -> list[EventResult]:
    """Tip-to-ridge contact in each alveolar event (see the module docstring)."""
    found = metrics._minimum_events(times, gap_mm, events, "alveolar", "min_tip_ridge_gap",
                                    TIP_CONTACT_MM)
    return [replace(r, visible=metrics.met_on_frames(video_times, video_gap_mm, r.start, r.end,
                                                     TIP_CONTACT_MM)) for r in found]


def tongue_smoothness(tongue: np.ndarray, fps: float, video_tongue: np.ndarray,
                      video_fps: float) -> list[Smoothness]:
    """RMS jerk (mm/s^3) and largest video-frame step (mm) of each tongue channel."""
    return [metrics.smoothness(name, np.asarray(tongue)[:, c], fps,
                               np.asarray(video_tongue)[:, c], video_fps)
            for c, name in enumerate(CHANNELS)]
