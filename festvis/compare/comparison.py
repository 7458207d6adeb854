"""Running several coarticulation models on one utterance and measuring each.

:func:`compare` computes every model's curves exactly as ``festvis curves``
does (:func:`festvis.curves.compute_curves`, same viseme map, frame rate and
head), measures them (:func:`festvis.model.measures.measure_alpha`) and
analyses them (:func:`festvis.compare.analysis.analyse`); with a reference it
also evaluates every model at the reference's times for the agreement figures.
The result, a :class:`Comparison`, is plain data that
:mod:`festvis.compare.report` writes out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..segments import Utterance
from .analysis import ModelMeasures, analyse
from .events import Event, find_events
from .metrics import Thresholds
from .models import ModelSpec
from .reference import PARAMS, Agreement, Reference, agreement

#: Target roles that are vowel key frames (their undershoot is measured).
VOWEL_ROLES = ("vowel", "long-vowel", "diphthong")


@dataclass
class ModelRun:
    """One model's curves, measures and analysis.

    Attributes
    ----------
    spec
        The model as given to ``--models``.
    curves
        Its :class:`festvis.curves.Curves` at the analysis frame rate (times, alpha,
        targets ...): what the measures, tables and plots are computed from.
    measures
        Measure name -> (T,) mm at the curve's frames.
    result
        The comparison measures.
    video_curves
        Its curves at the video frame rate (the same object when the rates agree).
    """

    spec: ModelSpec
    curves: Any
    measures: dict[str, np.ndarray]
    result: ModelMeasures
    video_curves: Any = None

    @property
    def label(self) -> str:
        """The model's label in reports."""
        return self.spec.label


@dataclass
class Comparison:
    """Everything a comparison report shows."""

    utterance: Utterance
    head: Any
    runs: list[ModelRun]
    events: list[Event]
    fps: float
    analysis_fps: float
    viseme_map: str
    thresholds: Thresholds
    reference: Reference | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def labels(self) -> list[str]:
        """The models' labels, in order."""
        return [r.label for r in self.runs]

    @property
    def targets(self) -> list:
        """The key frames (the same for every model: they come from the viseme map)."""
        return list(self.runs[0].curves.targets) if self.runs else []


def _tongue_results(head, curves, video_curves, utt) -> tuple[list, list]:
    """The tongue's event results (tip at the ridge; none without a rig) and smoothness."""
    from ..model.tongue_rig import tip_ridge_gap_mm
    from .tongue import alveolar_events, tip_contact, tongue_smoothness

    smooth = tongue_smoothness(curves.tongue, curves.fps, video_curves.tongue, video_curves.fps)
    gap = tip_ridge_gap_mm(curves.tongue, curves.alpha, head)
    if gap is None:
        return [], smooth
    video_gap = tip_ridge_gap_mm(video_curves.tongue, video_curves.alpha, head)
    return tip_contact(curves.times, gap, alveolar_events(utt.segments), video_curves.times,
                       video_gap), smooth


def _scalar_measures(head, alpha: np.ndarray) -> dict[str, float]:
    from ..model.measures import measure_alpha

    return {k: float(v) for k, v in measure_alpha(head, np.asarray(alpha, float)).items()}


def reference_mask(reference: Reference, duration: float) -> np.ndarray:
    """The reference frames that lie within the utterance, ``0 <= t <= duration``."""
    eps = 1e-9
    return (reference.times >= -eps) & (reference.times <= duration + eps)


def evaluate_at(spec: ModelSpec, utt: Utterance, targets: Sequence, times: np.ndarray,
                head=None, viseme_map="default", fps: float = 25.0) -> np.ndarray:
    """Model ``spec``'s alpha (T, 6) at arbitrary ``times`` (s), from the curves' targets.

    With ``head`` the post-steps of :func:`festvis.curves.compute_curves` (rounding
    lead, kinematic limits; ``targets`` placed with ``viseme_map`` at ``fps``) are
    applied as there, so that a model is compared with a reference as it is shown.
    """
    from ..coarticulation import get_model
    from ..coarticulation.poststeps import shown_trajectory

    model = get_model(spec.name, **spec.params)
    times = np.asarray(times, dtype=float)
    if head is None:
        return model.trajectory(utt.segments, targets, times)
    return shown_trajectory(model, utt, targets, times, head, viseme_map, fps)


def reference_targets(utt: Utterance, head, viseme_map: str, reference: Reference,
                      fps: float) -> list:
    """The key frames to evaluate the models at the reference's times with.

    They are placed at the reference's own frame rate when its times are uniform
    (as ``festvis fit`` does, so the two report the same errors for the same data;
    the placement of held targets depends on the rate), else at ``fps``.
    """
    from ..visemes import select_targets

    return select_targets(utt, viseme_map, _reference_rate(reference, fps), head)


def _reference_rate(reference: Reference, fps: float) -> float:
    """The rate :func:`reference_targets` places the key frames at."""
    from ..frames import infer_fps

    return infer_fps(reference.times) or fps


def model_agreement(spec: ModelSpec, head, utt: Utterance, targets: Sequence,
                    reference: Reference, viseme_map="default",
                    fps: float = 25.0) -> list[Agreement]:
    """RMSE and correlation of one model against the reference, per column.

    ``targets`` are the key frames (:func:`reference_targets`); the model is
    evaluated at the reference frames within the utterance.
    """
    from ..model.measures import measure_alpha

    mask = reference_mask(reference, utt.duration)
    if not mask.any():
        return []
    alpha = evaluate_at(spec, utt, targets, reference.times, head, viseme_map, fps)
    predicted: dict[str, np.ndarray] = {p: alpha[:, k] for k, p in enumerate(PARAMS)}
    if reference.measures:
        predicted.update(measure_alpha(head, alpha))
    return agreement(spec.label, predicted, reference, mask)


def model_curves(utt: Utterance, head, specs: Sequence[ModelSpec], *,
                 viseme_map: str = "default", fps: float = 25.0) -> list:
    """Every model's :class:`festvis.curves.Curves` at ``fps``, as :func:`compare` makes them.

    ``festvis compare`` computes the video's first, hands them to the video process and
    passes them to :func:`compare` (``video_curves``), which then does not compute them
    again.
    """
    from ..api import compute_curves

    return [compute_curves(utt, head=head, viseme_map=viseme_map, coarticulation=spec.name,
                           fps=fps, params=spec.params or None) for spec in specs]


def _reference_notes(reference: Reference | None, utt: Utterance, fps: float) -> list[str]:
    """What the report says about a reference that misses (part of) the utterance."""
    if reference is None:
        return []
    if not reference_mask(reference, utt.duration).any():
        return [f"the reference {reference.source} has no frame within the utterance "
                f"(0 .. {utt.duration:.3f} s); no agreement figures"]
    if reference.times[-1] < utt.duration - 1.0 / fps or reference.times[0] > 1.0 / fps:
        return [f"the reference covers {reference.times[0]:.3f} .. "
                f"{reference.times[-1]:.3f} s of the {utt.duration:.3f} s utterance"]
    return []


def _curves_pair(utt: Utterance, head, spec: ModelSpec, viseme_map, fps: float,
                 analysis_fps: float, given=None) -> tuple[Any, Any]:
    """A model's curves at ``analysis_fps`` and at ``fps`` (the same object when the rates
    agree); ``given``: its curves at ``fps``, already computed."""
    from ..api import compute_curves

    def at(rate):
        return compute_curves(utt, head=head, viseme_map=viseme_map, coarticulation=spec.name,
                              fps=rate, params=spec.params or None)

    if float(fps) == float(analysis_fps):
        curves = given if given is not None else at(analysis_fps)
        return curves, curves
    return at(analysis_fps), (given if given is not None else at(fps))


def compare(utt: Utterance, head, specs: Sequence[ModelSpec], *, viseme_map: str = "default",
            fps: float = 25.0, analysis_fps: float = 100.0, reference: Reference | None = None,
            thresholds: Thresholds | None = None,
            video_curves: Sequence | None = None) -> Comparison:
    """Run and measure every model on ``utt``.

    Parameters
    ----------
    utt
        A canonicalized utterance.
    head
        The articulatory model (:func:`festvis.model.load_model`).
    specs
        The coarticulation models (:func:`festvis.compare.models.parse_models`).
    viseme_map
        Name or path of the viseme map.
    fps
        Video frame rate, frames/s: of the side-by-side video, of the frame-to-frame
        steps and of the "closed on a video frame" counts.
    analysis_fps
        Frame rate of the curves the measures, tables and plots are computed from,
        frames/s (finer than the video's, so that a 50 ms consonant is not judged by
        one or two video frames).
    reference
        Reference trajectories for the agreement figures, or None.
    thresholds
        Criteria of the event measures.
    video_curves
        The models' curves at ``fps``, already computed (:func:`model_curves`, same
        utterance, head and viseme map), or None to compute them here.
    """
    from ..frames import check_fps
    from ..model.measures import measure_alpha
    from ..phonesets import features

    fps, analysis_fps = check_fps(fps, "fps"), check_fps(analysis_fps, "analysis_fps")
    thresholds = thresholds or Thresholds()
    events = find_events(utt.segments, features)
    corpus_alpha = np.asarray(head.viseme_alpha, dtype=float)
    corpus_measures = measure_alpha(head, corpus_alpha)
    rest = _scalar_measures(head, head.alpha_of("_"))
    notes = list(utt.notes) + _reference_notes(reference, utt, fps)
    ref_targets = (reference_targets(utt, head, viseme_map, reference, fps)
                   if reference is not None else [])
    if video_curves is not None and len(video_curves) != len(specs):
        raise ValueError(f"{len(video_curves)} video curves for {len(specs)} models")
    runs: list[ModelRun] = []
    vowel_targets: list[tuple[int, dict[str, float]]] | None = None
    for j, spec in enumerate(specs):
        curves, at_fps = _curves_pair(utt, head, spec, viseme_map, fps, analysis_fps,
                                      None if video_curves is None else video_curves[j])
        measures = {k: np.asarray(v, dtype=float)
                    for k, v in measure_alpha(head, curves.alpha).items()}
        video = (None if at_fps is curves
                 else (at_fps.times, at_fps.alpha, measure_alpha(head, at_fps.alpha)))
        if vowel_targets is None:
            vowel_targets = [(t.segment, _scalar_measures(head, t.alpha))
                             for t in curves.targets if t.role in VOWEL_ROLES]
        agree = (model_agreement(spec, head, utt, ref_targets, reference, viseme_map,
                                 _reference_rate(reference, fps))
                 if reference is not None else [])
        t_events, t_smooth = _tongue_results(head, curves, at_fps, utt)
        result = analyse(spec.label, curves.times, curves.alpha, measures, events,
                         fps=analysis_fps, corpus_alpha=corpus_alpha,
                         corpus_measures=corpus_measures, rest_measures=rest,
                         vowel_targets=vowel_targets, thresholds=thresholds, agreement=agree,
                         video=video, video_fps=fps, tongue_events=t_events,
                         tongue_smoothness=t_smooth)
        runs.append(ModelRun(spec, curves, measures, result, at_fps))
    return Comparison(utt, head, runs, events, float(fps), float(analysis_fps),
                      str(getattr(viseme_map, "name", viseme_map)), thresholds, reference, notes)

