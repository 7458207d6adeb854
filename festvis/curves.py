"""Articulatory curves of an utterance: alpha per video frame, their measures, and writers.

:func:`compute_curves` runs viseme selection (:mod:`festvis.visemes`), the model's
corpus visemes and a coarticulation model (:mod:`festvis.coarticulation`) and
returns a :class:`Curves`: the six parameters at every frame time ``k / fps``,
and the four tongue channels in mm (:mod:`festvis.tongue`), coarticulated by the
same model and kept inside the mouth by the model's tongue rig where it has one.
The writers save them as CSV or JSON (with the geometric measures in mm:
lip aperture, width, protrusion, jaw opening, lower lip to teeth; the tongue
channels after them) and the chosen visemes as a Praat TextGrid beside the phones.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from .coarticulation import PARAMS, CoarticulationModel, get_model
from .coarticulation.kinematics import DEFAULT_KINEMATICS, KinematicLimits
from .coarticulation.poststeps import shown_trajectory
from .errors import UsageError
from .fileio import write_text_atomic
from .frames import check_fps, frame_times
from .segments import Utterance
from .tongue import CHANNELS as TONGUE_CHANNELS
from .tongue import UNIT as TONGUE_UNIT
from .tongue import floor_tongue, hold_contact, target_values, tongue_trajectory
from .visemes import Target, VisemeMap, load_viseme_map, select_targets

if TYPE_CHECKING:  # pragma: no cover
    from .model import ArticulatoryModel

#: Frames measured at a time (bounds the memory of the points: chunk x P x 3 floats).
MEASURE_CHUNK = 2048
CURVE_FORMATS = (".csv", ".json")


@dataclass(eq=False)
class Curves:
    """The articulatory parameters of an utterance at the video frames.

    Attributes
    ----------
    times
        Frame times in seconds, ``k / fps``, shape ``(T,)``.
    alpha
        Articulatory parameters (jaw1, lips1, lips2, lips3, jaw2, lar1), ``(T, 6)``.
    targets
        The key frames they were computed from (with alpha).
    utterance
        The utterance.
    fps
        Frame rate in frames/s.
    coarticulation
        Name of the coarticulation model.
    viseme_map
        Name of the viseme map.
    params
        The coarticulation model's settings (``get_params()``).
    model
        The articulatory model (for measures and rendering).
    tongue
        The tongue channels (:data:`festvis.tongue.CHANNELS`) in mm, ``(T, 4)``.
    """

    times: np.ndarray
    alpha: np.ndarray
    targets: list[Target]
    utterance: Utterance
    fps: float
    coarticulation: str
    viseme_map: str
    params: dict[str, Any] = field(default_factory=dict)
    model: ArticulatoryModel | None = field(default=None, repr=False)
    tongue: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.tongue is None:
            self.tongue = np.zeros((len(self.times), len(TONGUE_CHANNELS)))

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return len(self.times)

    def channels(self, model: ArticulatoryModel | None = None) -> np.ndarray:
        """What the render mesh follows at every frame: alpha, then the tongue with a rig.

        ``(T, 6)`` for a model without a tongue rig (neutral tongue), ``(T, 10)`` with one
        (:attr:`festvis.model.ArticulatoryModel.n_channels`).
        """
        model = model or self.model
        if model is None or getattr(model, "tongue_rig", None) is None:
            return self.alpha
        return np.hstack([self.alpha, np.asarray(self.tongue, dtype=float)])

    def measures(self, model: ArticulatoryModel | None = None) -> dict[str, np.ndarray]:
        """Geometric measures (mm) at every frame: name -> ``(T,)`` array.

        Computed in chunks of :data:`MEASURE_CHUNK` frames so that long utterances
        do not hold every frame's points at once.
        """
        from .model import MEASURES, measure_alpha

        model = model or self.model
        if model is None:
            raise UsageError("curves have no articulatory model to measure with")
        out = {name: np.empty(self.n_frames) for name in MEASURES}
        for lo in range(0, self.n_frames, MEASURE_CHUNK):
            part = measure_alpha(model, self.alpha[lo:lo + MEASURE_CHUNK])
            for name in MEASURES:
                out[name][lo:lo + MEASURE_CHUNK] = part[name]
        return out

    def phones_at_frames(self) -> list[str]:
        """The canonical phone shown at each frame (the segment containing its time)."""
        segs = [s for s in self.utterance.segments if s.end > s.start] or \
            self.utterance.segments
        if not segs:
            return [""] * self.n_frames
        starts = np.array([s.start for s in segs])
        idx = np.clip(np.searchsorted(starts, self.times + 1e-9, side="right") - 1, 0,
                      len(segs) - 1)
        return [segs[i].phone or segs[i].label for i in idx]


def compute_curves(utt: Utterance, model: ArticulatoryModel | None = None, *,
                   viseme_map: str | Path | VisemeMap = "default",
                   coarticulation: str | CoarticulationModel = "cohen-massaro",
                   fps: float = 25.0, params: Mapping[str, Any] | None = None,
                   kinematics: KinematicLimits | None = DEFAULT_KINEMATICS,
                   rounding_lead: float | Literal["map"] | None = "map") -> Curves:
    """Compute the articulatory curves of an utterance at the video frame rate.

    Parameters
    ----------
    utt
        A canonicalized utterance (:func:`festvis.phonesets.canonicalize`).
    model
        Articulatory model giving the corpus visemes' parameters; ``None`` for the
        bundled generic head.
    viseme_map
        Viseme map name (``"default"``, ``"paper"``), TOML path, or loaded map.
    coarticulation
        Coarticulation model name (see :func:`festvis.coarticulation.available_models`)
        or a model object.
    fps
        Frame rate in frames/s; the curves have ``max(1, round(duration * fps))``
        frames at times ``k / fps``.
    params
        Settings of the coarticulation model (its constructor's keyword arguments).
    kinematics
        Velocity and acceleration limits of the lips and jaw, enforced on every
        model's trajectory (:func:`festvis.coarticulation.kinematics.limit_trajectory`);
        ``None`` keeps the model's raw trajectory (to study the model itself).
    rounding_lead
        Seconds: no rounded vowel's lip rounding shows earlier than this before its
        onset (:func:`festvis.coarticulation.rounding.limit_rounding_lead`; the
        German default, 50 ms, is explained there); ``None`` leaves the model's
        own anticipation. ``"map"`` (the default) takes the viseme map's
        ``context.rounding_lead_ms`` (missing: the German default; ``"off"``: none);
        a number or ``None`` overrides the map.

    Returns
    -------
    Curves
    """
    check_fps(fps, "fps")
    if model is None:
        from .model import load_model

        model = load_model()
    vmap = load_viseme_map(viseme_map)
    targets = select_targets(utt, vmap, fps, model)
    coart = get_model(coarticulation, **dict(params or {}))
    times = frame_times(utt.duration, fps)
    alpha = shown_trajectory(coart, utt, targets, times, model, vmap, fps,
                             kinematics=kinematics, rounding_lead=rounding_lead)
    tongue = shown_tongue(coart, utt, targets, times, alpha, model)
    get_params = getattr(coart, "get_params", None)
    return Curves(times=times, alpha=alpha, targets=targets, utterance=utt, fps=float(fps),
                  coarticulation=str(getattr(coart, "name", coarticulation)),
                  viseme_map=vmap.name, params=dict(get_params()) if get_params else {},
                  model=model, tongue=tongue)


def shown_tongue(coart: CoarticulationModel, utt: Utterance, targets: list[Target],
                 times: np.ndarray, alpha: np.ndarray,
                 model: ArticulatoryModel | None) -> np.ndarray:
    """The tongue channels (T, 4) in mm as festvis shows them: the phones' targets
    (:func:`festvis.tongue.target_values`) through the coarticulation model, above the
    floor of the mouth (:func:`festvis.tongue.floor_tongue`), the tip at the ridge through
    every t d n l (:func:`festvis.tongue.hold_contact`) and inside the mouth of ``model``
    at each frame's ``alpha`` (:func:`festvis.model.tongue_rig.limit_tongue`; the last two
    need the model's tongue rig)."""
    from .model.tongue_rig import limit_tongue

    raw = floor_tongue(tongue_trajectory(coart, utt.segments, targets,
                                         target_values(targets, utt, model=model), times))
    if model is None:
        return raw
    return limit_tongue(hold_contact(raw, alpha, times, utt.segments, model), alpha, model)


# ---------------------------------------------------------------------------
# writers
# ---------------------------------------------------------------------------


def _f(x: float, digits: int = 6) -> str:
    s = f"{x:.{digits}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def curves_csv(curves: Curves, model: ArticulatoryModel | None = None) -> str:
    """The curves as CSV text: ``frame,time,phone,<6 parameters>,<measures in mm>,
    <4 tongue channels in mm>`` (the tongue last, so readers of the older columns by
    position still read them)."""
    meas = curves.measures(model)
    phones = curves.phones_at_frames()
    header = ["frame", "time", "phone", *PARAMS, *meas, *TONGUE_CHANNELS]
    lines = [",".join(header)]
    cols = list(meas.values()) + [np.asarray(curves.tongue)[:, c]
                                  for c in range(len(TONGUE_CHANNELS))]
    for k in range(curves.n_frames):
        phone = phones[k]
        if any(ch in phone for ch in ',"\n'):
            phone = '"' + phone.replace('"', '""') + '"'
        row = [str(k), _f(curves.times[k]), phone,
               *(_f(v) for v in curves.alpha[k]), *(_f(c[k], 4) for c in cols)]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def _r(x: float, digits: int = 6) -> float:
    v = round(float(x), digits)
    return 0.0 if v == 0 else v


def target_record(t: Target, fps: float) -> dict[str, Any]:
    """A JSON-ready description of one key frame."""
    return {
        "time": _r(t.time), "end": _r(t.end),
        "frame": round(t.time * fps) if t.frames is None else t.frames[0],
        "last_frame": round(t.end * fps) if t.frames is None else t.frames[1],
        "viseme": t.viseme, "label": t.label, "phone": t.phone, "part": t.part,
        "segment": t.segment, "role": t.role, "context": t.context,
        "alpha": None if t.alpha is None else [_r(a) for a in t.alpha],
    }


def curves_json(curves: Curves, model: ArticulatoryModel | None = None) -> str:
    """The curves as a JSON document (times in s, measures in mm)."""
    meas = curves.measures(model)
    utt = curves.utterance
    doc = {
        "format": "festvis-curves",
        "version": 1,
        "source": utt.source,
        "fps": curves.fps,
        "n_frames": curves.n_frames,
        "duration_s": utt.duration,
        "viseme_map": curves.viseme_map,
        "coarticulation": {"name": curves.coarticulation, "params": curves.params},
        "params": list(PARAMS),
        "times": [_r(t) for t in curves.times],
        "phones": curves.phones_at_frames(),
        "alpha": [[_r(v) for v in row] for row in curves.alpha],
        "measures": {name: [_r(v, 4) for v in col] for name, col in meas.items()},
        "tongue_channels": list(TONGUE_CHANNELS),
        "tongue_unit": TONGUE_UNIT,
        "tongue": [[_r(v, 4) for v in row] for row in np.asarray(curves.tongue)],
        "keyframes": [target_record(t, curves.fps) for t in curves.targets],
        "segments": [{"label": s.label, "phone": s.phone, "start": s.start, "end": s.end}
                     for s in utt.segments],
    }
    return json.dumps(doc, indent=1, default=str) + "\n"


def write_curves(curves: Curves, path: str | os.PathLike[str],
                 model: ArticulatoryModel | None = None) -> Path:
    """Write the curves to ``path``: ``.csv`` or ``.json`` by its suffix (atomically)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        text = curves_csv(curves, model)
    elif suffix == ".json":
        text = curves_json(curves, model)
    else:
        raise UsageError(f"{path}: curves are written as .csv or .json, not {suffix or 'no'} "
                         "suffix")
    write_text_atomic(path, text)
    return path


def viseme_textgrid(curves: Curves):
    """A praatio Textgrid with tiers ``phones``, ``visemes`` and ``keyframes``.

    ``phones``: the canonical phone of each segment; ``visemes``: for each segment
    the viseme(s) chosen for it (``/utu/ /iti/``; empty for the glottal stop);
    ``keyframes``: a point at every key time (start and end of a hold). Praat has
    no zero-length intervals, so zero-length segments appear only in
    ``keyframes``.
    """
    from praatio import textgrid

    utt = curves.utterance
    t_max = max(utt.duration, float(curves.times[-1]) if curves.n_frames else 0.0, 1e-3)
    by_segment: dict[int, list[str]] = {}
    for t in curves.targets:
        by_segment.setdefault(t.segment, [])
        if t.label not in by_segment[t.segment]:
            by_segment[t.segment].append(t.label)
    phones, visemes = [], []
    for i, s in enumerate(utt.segments):
        if s.end - s.start <= 1e-9:
            continue
        phones.append((s.start, s.end, s.phone or s.label))
        visemes.append((s.start, s.end, " ".join(by_segment.get(i, []))))
    points: dict[float, list[str]] = {}
    for t in curves.targets:
        for when in ((t.time, t.end) if t.held else (t.time,)):
            key = round(when, 6)
            if t.label not in points.setdefault(key, []):
                points[key].append(t.label)
    tg = textgrid.Textgrid()
    tg.addTier(textgrid.IntervalTier("phones", phones, 0.0, t_max))
    tg.addTier(textgrid.IntervalTier("visemes", visemes, 0.0, t_max))
    tg.addTier(textgrid.PointTier("keyframes",
                                  [(when, " ".join(labels)) for when, labels in
                                   sorted(points.items()) if 0.0 <= when <= t_max],
                                  0.0, t_max))
    return tg


def write_textgrid(curves: Curves, path: str | os.PathLike[str]) -> Path:
    """Write :func:`viseme_textgrid` as a long-format TextGrid (UTF-8), atomically."""
    from .fileio import atomic_path

    path = Path(path)
    tg = viseme_textgrid(curves)
    with atomic_path(path) as tmp:
        tg.save(str(tmp), format="long_textgrid", includeBlankSpaces=True)
    return path


# ---------------------------------------------------------------------------
# overshoot
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Excursion:
    """A stretch of frames where a curve leaves the range of the corpus visemes.

    Attributes
    ----------
    quantity
        A measure (``"lip_aperture_mm"``, in mm) or a parameter (``"lips1"``).
    start, end
        Times (s) of the first and last frame outside the range.
    peak_time
        Time (s) of the largest excess; ``phone`` is the phone there.
    excess
        How far beyond the range at the peak (mm for measures, alpha units for
        parameters); ``side`` is ``"above"`` or ``"below"``.
    low, high
        The corpus range of the quantity.
    """

    quantity: str
    start: float
    end: float
    peak_time: float
    phone: str
    excess: float
    side: str
    low: float
    high: float


def corpus_ranges(model: ArticulatoryModel) -> dict[str, tuple[float, float]]:
    """Range (min, max) of every parameter and measure over the model's corpus visemes."""
    from .model import measure_alpha

    va = np.asarray(model.viseme_alpha, dtype=float)
    out = {p: (float(va[:, i].min()), float(va[:, i].max())) for i, p in enumerate(PARAMS)}
    for name, vals in measure_alpha(model, va).items():
        out[name] = (float(vals.min()), float(vals.max()))
    return out


def excursions(curves: Curves, model: ArticulatoryModel | None = None,
               tolerance: float = 1e-9) -> list[Excursion]:
    """Every stretch where a parameter or measure leaves its corpus range.

    A shape-preserving model (``pchip``, ``linear``, ``cohen-massaro``,
    ``ohman``) keeps every parameter within the range of its targets; the cubic
    ``spline`` overshoots between close key frames of different value. This says
    where and by how much.
    """
    model = model or curves.model
    if model is None:
        raise UsageError("curves have no articulatory model to measure with")
    ranges = corpus_ranges(model)
    series = {p: curves.alpha[:, i] for i, p in enumerate(PARAMS)}
    series.update(curves.measures(model))
    phones = curves.phones_at_frames()
    out: list[Excursion] = []
    for name, values in series.items():
        low, high = ranges[name]
        for side, excess in (("above", values - high), ("below", low - values)):
            outside = excess > tolerance
            if not outside.any():
                continue
            edges = np.flatnonzero(np.diff(np.concatenate(([0], outside.astype(int), [0]))))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                k = a + int(np.argmax(excess[a:b]))
                out.append(Excursion(name, float(curves.times[a]), float(curves.times[b - 1]),
                                     float(curves.times[k]), phones[k], float(excess[k]), side,
                                     low, high))
    return out
