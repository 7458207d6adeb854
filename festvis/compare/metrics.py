"""Articulatory measures of one trajectory: closures, contacts, rounding, targets, rest.

Pure functions over plain arrays: ``times`` (T,) in seconds at a uniform frame
rate, tracks of geometric measures in mm (from
:func:`festvis.model.measures.measure_alpha`) or parameter values, and the
:class:`~festvis.compare.events.Event` spans of the utterance. Between frames
the tracks are taken as piecewise linear, so the value at a segment boundary
and the time a threshold is crossed are interpolated, not rounded to a frame.

Each event measure returns one :class:`EventResult` per event; the per-model
summary of :mod:`festvis.compare.table` averages them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .events import Event

NAN = float("nan")


@dataclass(frozen=True)
class Thresholds:
    """The criteria the event measures apply, in mm and seconds.

    Attributes
    ----------
    closure_mm
        Lip aperture at or below which the lips count as closed.
    contact_mm
        Lower-lip to upper-teeth distance at or below which /f v/ count as in contact.
    target_mm
        Distance in measure space (mm) within which a vowel counts as on target.
    rest_mm
        Distance in measure space (mm) from the rest position within which the
        face counts as at rest.
    rounding_fraction
        The rounding onset is where lip protrusion has covered this fraction of
        its rise from the pre-vowel minimum to the in-vowel maximum.
    rounding_min_mm
        A smaller rise than this is no rounding gesture (lead undefined).
    rounding_window_s
        How far before a rounded vowel's onset the pre-vowel minimum is looked for.
    """

    closure_mm: float = 1.0
    contact_mm: float = 1.0
    target_mm: float = 1.0
    rest_mm: float = 1.0
    rounding_fraction: float = 0.5
    rounding_min_mm: float = 0.5
    rounding_window_s: float = 0.5


@dataclass(frozen=True)
class EventResult:
    """One event measure of one trajectory.

    Attributes
    ----------
    kind
        The event kind (``"bilabial"``, ``"labiodental"``, ``"rounded_vowel"``,
        ``"vowel"``, ``"pause"``).
    measure
        What ``value`` is, e.g. ``"min_lip_aperture"``.
    index, phone, start, end
        The segment (index in the utterance, canonical phone, span in s).
    value
        The measured value in ``unit``; NaN where undefined.
    unit
        ``"mm"`` or ``"ms"``.
    reached
        Whether the event's criterion was met (closure, contact, on target, at rest,
        a rounding gesture present).
    onset_ms
        When the criterion was first met, in ms relative to the segment onset
        (negative: before the onset); NaN if never, and for closures and contacts
        that already held in the middle of the previous segment (lips closed from
        the rest position or a preceding bilabial).
    extremum_ms
        Time of the extremum (smallest aperture or distance, largest protrusion)
        in ms relative to the segment onset.
    share
        Fraction of the segment's duration during which the criterion holds.
    visible
        Whether the criterion holds on a video frame within the segment (closures
        and contacts; None where not computed): a closure between two frames is
        not seen in the video.
    """

    kind: str
    measure: str
    index: int
    phone: str
    start: float
    end: float
    value: float
    unit: str
    reached: bool
    onset_ms: float = NAN
    extremum_ms: float = NAN
    share: float = NAN
    visible: bool | None = None


@dataclass(frozen=True)
class RangeExcess:
    """How far a track leaves a range (the corpus's range of a parameter or measure).

    Attributes
    ----------
    name
        The parameter or measure.
    low, high
        The range.
    max_excess
        Largest distance outside ``[low, high]`` over all frames (0 if inside), in
        the track's unit.
    share_outside
        Fraction of frames outside the range.
    """

    name: str
    low: float
    high: float
    max_excess: float
    share_outside: float


@dataclass(frozen=True)
class Smoothness:
    """Smoothness of one track at its frame rate.

    Attributes
    ----------
    name
        The parameter or measure.
    rms_jerk
        Root mean square of the third time derivative (finite differences), in the
        track's unit per s^3; NaN for fewer than 4 frames.
    max_step
        Largest change between consecutive frames, in the track's unit.
    step_fps
        The frame rate ``max_step`` was measured at (the video's, where it differs
        from the analysis rate of ``rms_jerk``).
    """

    name: str
    rms_jerk: float
    max_step: float
    step_fps: float = NAN


# --------------------------------------------------------------------------- helpers


def window(times: np.ndarray, x: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the samples of the piecewise-linear track ``x(times)`` on ``[t0, t1]``.

    The result holds the interpolated values at ``t0`` and ``t1`` and every frame
    strictly between; outside the frames' span the track is held constant. ``x``
    may be (T,) or (T, K).
    """
    times = np.asarray(times, dtype=float)
    x = np.asarray(x, dtype=float)
    t0, t1 = float(t0), float(max(t1, t0))
    inner = (times > t0) & (times < t1)
    tt = np.concatenate([[t0], times[inner], [t1]])
    if x.ndim == 1:
        xx = np.interp(tt, times, x)
    else:
        xx = np.stack([np.interp(tt, times, x[:, k]) for k in range(x.shape[1])], axis=1)
    return tt, xx


def first_crossing(tt: np.ndarray, xx: np.ndarray, level: float, *, below: bool) -> float:
    """Return the first time the piecewise-linear track reaches ``level``.

    With ``below`` the track must come down to ``level`` or lower, otherwise up to
    it or higher. NaN if it never does. Linear interpolation between samples.
    """
    ok = xx <= level if below else xx >= level
    if not ok.any():
        return NAN
    k = int(np.argmax(ok))
    if k == 0:
        return float(tt[0])
    x0, x1 = xx[k - 1], xx[k]
    frac = 0.0 if x1 == x0 else (level - x0) / (x1 - x0)
    return float(tt[k - 1] + np.clip(frac, 0.0, 1.0) * (tt[k] - tt[k - 1]))


def share_where(tt: np.ndarray, xx: np.ndarray, level: float, *, below: bool) -> float:
    """Fraction of ``[tt[0], tt[-1]]`` during which the linear track is at/below ``level``.

    (``below=False``: at/above.) Each linear piece contributes the part of its
    span on the right side of ``level``.
    """
    span = float(tt[-1] - tt[0])
    if span <= 0:
        ok = xx[0] <= level if below else xx[0] >= level
        return float(ok)
    d = (level - xx) if below else (xx - level)
    total = 0.0
    for k in range(len(tt) - 1):
        a, b, dt = d[k], d[k + 1], tt[k + 1] - tt[k]
        if a >= 0 and b >= 0:
            total += dt
        elif a >= 0 or b >= 0:
            total += dt * max(a, b) / abs(a - b)
    return float(total / span)


def _ms(t: float, t0: float) -> float:
    return NAN if math.isnan(t) else 1000.0 * (t - t0)


def _of_kind(events: Sequence[Event], kind: str) -> list[Event]:
    return [e for e in events if e.kind == kind]


# --------------------------------------------------------------------------- event measures


def _minimum_events(times, track, events, kind, measure, level) -> list[EventResult]:
    out = []
    for e in _of_kind(events, kind):
        tt, xx = window(times, track, e.start, e.end)
        k = int(np.argmin(xx))
        reached = bool(xx[k] <= level)
        wt, wx = window(times, track, e.prev_mid, e.end)
        # closed already in the middle of the previous segment (rest, a preceding
        # bilabial): the closure has no onset of its own
        onset = NAN if wx[0] <= level else first_crossing(wt, wx, level, below=True)
        out.append(EventResult(
            kind, measure, e.index, e.phone, e.start, e.end, float(xx[k]), "mm", reached,
            onset_ms=_ms(onset, e.start), extremum_ms=_ms(float(tt[k]), e.start),
            share=share_where(tt, xx, level, below=True)))
    return out


def bilabial_closure(times: np.ndarray, aperture_mm: np.ndarray, events: Sequence[Event],
                     thresholds: Thresholds = Thresholds()) -> list[EventResult]:
    """Lip closure in each bilabial segment.

    ``value`` is the smallest lip aperture within the segment (mm); ``reached`` is
    true when it is at most ``thresholds.closure_mm``; ``onset_ms`` is when the
    aperture first fell to the threshold, searched from the middle of the previous
    segment, relative to the segment onset (negative = anticipated closure; NaN
    when the lips were closed already there); ``share`` the fraction of the
    segment with the lips closed.
    """
    return _minimum_events(times, aperture_mm, events, "bilabial", "min_lip_aperture",
                           thresholds.closure_mm)


def labiodental_contact(times: np.ndarray, lowerlip_teeth_mm: np.ndarray,
                        events: Sequence[Event],
                        thresholds: Thresholds = Thresholds()) -> list[EventResult]:
    """Lower-lip to upper-teeth contact in each labiodental (/f v/, the /f/ of /pf/).

    ``value`` is the smallest lower-lip to upper-teeth distance in the segment (mm);
    the other fields as in :func:`bilabial_closure`, with ``thresholds.contact_mm``.
    """
    return _minimum_events(times, lowerlip_teeth_mm, events, "labiodental",
                           "min_lowerlip_teeth", thresholds.contact_mm)


def rounding_lead(times: np.ndarray, protrusion_mm: np.ndarray, events: Sequence[Event],
                  thresholds: Thresholds = Thresholds()) -> list[EventResult]:
    """Anticipatory rounding before each rounded vowel.

    The rise of lip protrusion from its minimum in the ``rounding_window_s`` before
    the vowel (not reaching back into an earlier rounded vowel) to its maximum
    within the vowel is the rounding gesture; its onset is where the rise has
    covered ``rounding_fraction``. ``value`` is the lead of that onset before the
    vowel's acoustic onset in ms (positive = anticipation, negative = lag);
    ``extremum_ms`` is the time of maximal protrusion. A rise smaller than
    ``rounding_min_mm`` is no gesture: ``reached`` false, ``value`` NaN.
    """
    out = []
    rounded = _of_kind(events, "rounded_vowel")
    for e in rounded:
        ws = e.start - thresholds.rounding_window_s
        earlier = [r.end for r in rounded if r.end <= e.start and r.index != e.index]
        if earlier:
            ws = max(ws, max(earlier))
        ws = max(ws, float(times[0]))
        pt, px = window(times, protrusion_mm, ws, e.start)
        kb = int(np.argmin(px))
        vt, vx = window(times, protrusion_mm, e.start, e.end)
        kp = int(np.argmax(vx))
        base, peak = float(px[kb]), float(vx[kp])
        rise = peak - base
        if rise < thresholds.rounding_min_mm:
            out.append(EventResult("rounded_vowel", "rounding_lead", e.index, e.phone, e.start,
                                   e.end, NAN, "ms", False,
                                   extremum_ms=_ms(float(vt[kp]), e.start)))
            continue
        level = base + thresholds.rounding_fraction * rise
        gt, gx = window(times, protrusion_mm, float(pt[kb]), float(vt[kp]))
        onset = first_crossing(gt, gx, level, below=False)
        out.append(EventResult(
            "rounded_vowel", "rounding_lead", e.index, e.phone, e.start, e.end,
            1000.0 * (e.start - onset), "ms", True, onset_ms=_ms(onset, e.start),
            extremum_ms=_ms(float(vt[kp]), e.start)))
    return out


def vowel_undershoot(times: np.ndarray, measures_mm: np.ndarray, events: Sequence[Event],
                     targets: Sequence[tuple[int, np.ndarray]],
                     thresholds: Thresholds = Thresholds()) -> list[EventResult]:
    """How close each vowel comes to its viseme target.

    Parameters
    ----------
    measures_mm
        (T, K) geometric measures in mm (e.g. aperture, width, protrusion, jaw opening).
    targets
        ``(segment index, target measures (K,) in mm)`` for every vowel target; a
        diphthong may have two.

    Returns
    -------
    list of EventResult
        One per target of a vowel event: ``value`` is the closest approach (Euclidean
        distance in the K measures, mm) within the segment, ``extremum_ms`` its time,
        ``reached`` whether it is within ``thresholds.target_mm``.
    """
    by_index = {e.index: e for e in _of_kind(events, "vowel")}
    out = []
    for index, target in targets:
        e = by_index.get(index)
        if e is None:
            continue
        tt, xx = window(times, measures_mm, e.start, e.end)
        dist = np.linalg.norm(xx - np.asarray(target, dtype=float)[None, :], axis=1)
        k = int(np.argmin(dist))
        out.append(EventResult(
            "vowel", "target_undershoot", e.index, e.phone, e.start, e.end, float(dist[k]),
            "mm", bool(dist[k] <= thresholds.target_mm),
            onset_ms=_ms(first_crossing(tt, dist, thresholds.target_mm, below=True), e.start),
            extremum_ms=_ms(float(tt[k]), e.start),
            share=share_where(tt, dist, thresholds.target_mm, below=True)))
    return out


def rest_in_pauses(times: np.ndarray, measures_mm: np.ndarray, events: Sequence[Event],
                   rest_mm: np.ndarray, thresholds: Thresholds = Thresholds()) -> list[EventResult]:
    """Whether the face comes to rest in each pause.

    ``value`` is the closest approach to the rest position (distance in the K
    measures, mm) within the pause; ``reached`` whether it is within
    ``thresholds.rest_mm``; ``share`` the fraction of the pause spent at rest.
    """
    out = []
    rest = np.asarray(rest_mm, dtype=float)
    for e in _of_kind(events, "pause"):
        tt, xx = window(times, measures_mm, e.start, e.end)
        dist = np.linalg.norm(xx - rest[None, :], axis=1)
        k = int(np.argmin(dist))
        out.append(EventResult(
            "pause", "distance_from_rest", e.index, e.phone, e.start, e.end, float(dist[k]),
            "mm", bool(dist[k] <= thresholds.rest_mm),
            onset_ms=_ms(first_crossing(tt, dist, thresholds.rest_mm, below=True), e.start),
            extremum_ms=_ms(float(tt[k]), e.start),
            share=share_where(tt, dist, thresholds.rest_mm, below=True)))
    return out


# --------------------------------------------------------------------------- whole-track measures


def range_excess(name: str, track: np.ndarray, low: float, high: float) -> RangeExcess:
    """How far ``track`` goes beyond ``[low, high]`` (see :class:`RangeExcess`)."""
    x = np.asarray(track, dtype=float)
    excess = np.maximum(x - high, 0.0) + np.maximum(low - x, 0.0)
    return RangeExcess(name, float(low), float(high),
                       float(excess.max()) if x.size else 0.0,
                       float((excess > 0).mean()) if x.size else 0.0)


def corpus_ranges(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column minimum and maximum of (N, K) corpus values (visemes x parameters)."""
    v = np.asarray(values, dtype=float)
    return v.min(axis=0), v.max(axis=0)


def max_step(track: np.ndarray) -> float:
    """Largest absolute change between consecutive samples (0 for fewer than two)."""
    x = np.asarray(track, dtype=float)
    return float(np.abs(np.diff(x)).max()) if x.size > 1 else 0.0


def smoothness(name: str, track: np.ndarray, fps: float,
               video_track: np.ndarray | None = None, video_fps: float | None = None
               ) -> Smoothness:
    """RMS jerk (unit/s^3) of a track sampled at ``fps``, and its largest step.

    The step is measured on ``video_track`` (sampled at ``video_fps``) when given,
    else on ``track``.
    """
    x = np.asarray(track, dtype=float)
    if video_track is None:
        step, step_fps = max_step(x), float(fps)
    else:
        step, step_fps = max_step(video_track), float(video_fps or fps)
    if x.size < 4:
        return Smoothness(name, NAN, step, step_fps)
    jerk = np.diff(x, n=3) * fps**3
    return Smoothness(name, float(np.sqrt(np.mean(jerk**2))), step, step_fps)


def met_on_frames(times: np.ndarray, track: np.ndarray, start: float, end: float,
                  level: float) -> bool:
    """Whether some frame at a time in ``[start, end)`` has ``track <= level``."""
    t = np.asarray(times, dtype=float)
    sel = (t >= start - 1e-9) & (t < end - 1e-9)
    return bool(np.any(np.asarray(track, dtype=float)[sel] <= level))
