"""All the comparison measures of one model's trajectory on one utterance.

:func:`analyse` gathers the event measures, the range excess and the
smoothness of :mod:`festvis.compare.metrics` (and, with a reference, the
agreement of :mod:`festvis.compare.reference`) into one :class:`ModelMeasures`,
from plain arrays: the trajectory, its geometric measures, the corpus values
that define the model's range, the rest position and the vowel targets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from . import metrics
from .events import Event
from .metrics import EventResult, RangeExcess, Smoothness, Thresholds
from .reference import PARAMS, Agreement

#: The measures (mm) that make up "measure space" for target and rest distances.
SHAPE_MEASURES = ("lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm", "jaw_opening_mm")
#: Every measure the report shows over time (the four above and the f/v contact gap).
PLOT_MEASURES = (*SHAPE_MEASURES, "lowerlip_teeth_mm")


@dataclass(frozen=True)
class ModelMeasures:
    """The comparison measures of one coarticulation model on one utterance.

    Attributes
    ----------
    model
        The coarticulation model's name (as given to ``--models``).
    events
        One :class:`~festvis.compare.metrics.EventResult` per event measure.
    param_excess, measure_excess
        Excess beyond the corpus range, per parameter and per measure.
    param_smoothness, measure_smoothness
        RMS jerk and largest step, per parameter and per measure.
    agreement
        RMSE and correlation with the reference (empty without one).
    fps
        The analysis frame rate the trajectory was sampled at.
    video_fps
        The video frame rate (for the visibility of closures and the frame steps).
    tongue_smoothness
        RMS jerk and largest step of each tongue channel (:mod:`festvis.compare.tongue`).
    """

    model: str
    events: list[EventResult]
    param_excess: list[RangeExcess]
    measure_excess: list[RangeExcess]
    param_smoothness: list[Smoothness]
    measure_smoothness: list[Smoothness]
    fps: float
    video_fps: float
    agreement: list[Agreement] = field(default_factory=list)
    tongue_smoothness: list[Smoothness] = field(default_factory=list)

    def of_kind(self, kind: str) -> list[EventResult]:
        """The event results of one kind (``"bilabial"``, ``"pause"``, ...)."""
        return [e for e in self.events if e.kind == kind]


def measure_matrix(measures: Mapping[str, np.ndarray], names: Sequence[str] = SHAPE_MEASURES
                   ) -> np.ndarray:
    """Stack the named measures into an (..., K) array (the last axis in ``names`` order)."""
    return np.stack([np.asarray(measures[n], dtype=float) for n in names], axis=-1)


def analyse(model: str, times: np.ndarray, alpha: np.ndarray,
            measures: Mapping[str, np.ndarray], events: Sequence[Event], *, fps: float,
            corpus_alpha: np.ndarray, corpus_measures: Mapping[str, np.ndarray],
            rest_measures: Mapping[str, float],
            vowel_targets: Sequence[tuple[int, Mapping[str, float]]],
            thresholds: Thresholds | None = None,
            agreement: Sequence[Agreement] = (),
            video: tuple[np.ndarray, np.ndarray, Mapping[str, np.ndarray]] | None = None,
            video_fps: float | None = None, tongue_events: Sequence[EventResult] = (),
            tongue_smoothness: Sequence[Smoothness] = ()) -> ModelMeasures:
    """Compute every comparison measure of one trajectory.

    Parameters
    ----------
    model
        The coarticulation model's name.
    times
        (T,) frame times in s (uniform, ``fps``).
    alpha
        (T, 6) parameters.
    measures
        Measure name -> (T,) values in mm (at least :data:`PLOT_MEASURES`).
    events
        The utterance's events (:func:`festvis.compare.events.find_events`).
    corpus_alpha, corpus_measures
        (N, 6) parameters and measure -> (N,) mm of the model's corpus visemes: their
        range is the range a trajectory should stay in.
    rest_measures
        Measures (mm) of the rest position.
    vowel_targets
        ``(segment index, target measures in mm)`` for each vowel key frame.
    video
        ``(times, alpha, measures)`` of the same model at the video frame rate
        ``video_fps``, if it differs from ``fps``: the frame-to-frame steps and
        whether a closure or contact falls on a video frame are measured there.
    tongue_events, tongue_smoothness
        The tongue's results (:mod:`festvis.compare.tongue`), kept as they are.
    """
    thresholds = thresholds or Thresholds()
    times = np.asarray(times, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    shape = measure_matrix(measures)
    if video is None:
        video, video_fps = (times, alpha, measures), fps
    v_times, v_alpha, v_measures = video
    v_times = np.asarray(v_times, dtype=float)
    v_alpha = np.asarray(v_alpha, dtype=float)
    rows: list[EventResult] = []
    for found, track, level in (
            (metrics.bilabial_closure(times, measures["lip_aperture_mm"], events, thresholds),
             "lip_aperture_mm", thresholds.closure_mm),
            (metrics.labiodental_contact(times, measures["lowerlip_teeth_mm"], events,
                                         thresholds), "lowerlip_teeth_mm",
             thresholds.contact_mm)):
        rows += [replace(r, visible=metrics.met_on_frames(v_times, v_measures[track], r.start,
                                                          r.end, level)) for r in found]
    rows += metrics.rounding_lead(times, measures["lip_protrusion_mm"], events, thresholds)
    targets = [(i, np.array([t[n] for n in SHAPE_MEASURES], dtype=float))
               for i, t in vowel_targets]
    rows += metrics.vowel_undershoot(times, shape, events, targets, thresholds)
    rest = np.array([rest_measures[n] for n in SHAPE_MEASURES], dtype=float)
    rows += metrics.rest_in_pauses(times, shape, events, rest, thresholds)
    lo, hi = metrics.corpus_ranges(corpus_alpha)
    p_ex = [metrics.range_excess(p, alpha[:, k], lo[k], hi[k]) for k, p in enumerate(PARAMS)]
    m_ex = []
    for n in PLOT_MEASURES:
        c = np.asarray(corpus_measures[n], dtype=float)
        m_ex.append(metrics.range_excess(n, measures[n], float(c.min()), float(c.max())))
    p_sm = [metrics.smoothness(p, alpha[:, k], fps, v_alpha[:, k], video_fps)
            for k, p in enumerate(PARAMS)]
    m_sm = [metrics.smoothness(n, measures[n], fps, v_measures[n], video_fps)
            for n in PLOT_MEASURES]
    rows += list(tongue_events)
    return ModelMeasures(model, rows, p_ex, m_ex, p_sm, m_sm, float(fps), float(video_fps),
                         list(agreement), list(tongue_smoothness))
