"""ARKit blendshape curves: the head's motion fitted with the 52 ARKit-named shapes.

Avatars rigged for Apple's ARKit face tracking (and the tools that emit its curves, such as
NVIDIA Audio2Face-3D) are driven by 52 named blendshape weights in 0..1. This module
expresses festvis's motion in them: at every frame the displacement of the head's model
points from the neutral face, ``p(alpha_t) - p_neutral``, is fitted by a non-negative
combination of the ARKit shapes with every weight bounded to 0..1 (bounded least squares,
:func:`scipy.optimize.lsq_linear`, with a small ridge term, :data:`RIDGE_CM`); what the
shapes cannot express is the fitting error, reported per frame (RMS and maximum over the
points, mm).

Which shapes. The bundled head is the MakeHuman head, and its extract carries 15 of
MakeHuman's CC0 "Face Units", ARKit-named shape targets on the same mesh
(:data:`festvis.model.generic.makehuman.UNITS`). Every model point is a vertex of that mesh,
so these ARKit shapes are the face units' own displacements at the points (weight 1 = the
face unit at full weight, as an ARKit rig's shape key would be), named as the face units and
ARKit name them: ``jawOpen``, ``mouthClose``, ``mouthFunnel``, ``mouthPucker``,
``mouthStretchLeft/Right``, ``mouthPressLeft/Right``, ``mouthRollLower``, ``mouthRollUpper``,
``mouthUpperUpLeft/Right`` (the generator's upper-lip raise), ``eyeBlinkLeft/Right`` and
``tongueOut``. ``tongueOut`` moves only tongue vertices, none of
them a model point, so it is not fitted to the points: it comes from the tongue channels
(:func:`tongue_out`), as the share of the way the tongue tip has come from the upper
incisors' edge towards where the face unit at full weight puts it (2.7 cm in front of the
resting tip): 0 while the tip is behind the teeth, about 0.1 for a dental. The ARKit
shapes with no face unit fall back to a gesture of the articulatory generator that made
the head's corpus (:mod:`festvis.model.generic.articulation`), on the same points, at
weight 1 the largest excursion of that gesture among the corpus visemes:

==================  ===========================================================
jawForward          jaw advance
mouthLowerDownL/R   the lower lip's share of lip opening beyond the jaw, per half
==================  ===========================================================

Which shape came from where is :attr:`ArkitShapes.origin` (written into the JSON as
``shape_origin``). "Left" is the speaker's left (festvis's +x), as in ARKit, where
``eyeBlinkLeft`` closes the subject's left eye (the face units agree: ``mouthStretchLeft``
moves the +x commissure). The generator's halves are split by a linear ramp 1.2 cm wide
across the midline, so a left and right weight of the same value give the symmetric
gesture. The other 34 names (eye gaze, squint and wide, brows, cheeks, nose, jaw and mouth
sideways, smile, frown, dimple, shrug) have neither a face unit nor a generator gesture:
their curves are 0. The larynx moves in festvis and has no ARKit shape: it is part of the
error.

Only the bundled generic head itself can be fitted so (the shapes are on its points and
its neutral face is the MakeHuman neutral); another model, individualized or built from a
corpus, is refused with an error that says why.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from functools import lru_cache

import numpy as np

from ..errors import ModelError

#: The 52 ARKit blendshape names in the order of Apple's documentation of
#: ``ARFaceAnchor.BlendShapeLocation`` (left eye, right eye, mouth and jaw, eyebrows,
#: cheeks, nose, tongue).
ARKIT_NAMES: tuple[str, ...] = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft",
    "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
    "eyeSquintRight", "eyeWideRight",
    "jawForward", "jawLeft", "jawRight", "jawOpen",
    "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft", "mouthRight",
    "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight",
    "mouthUpperUpLeft", "mouthUpperUpRight",
    "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight",
    "cheekPuff", "cheekSquintLeft", "cheekSquintRight",
    "noseSneerLeft", "noseSneerRight",
    "tongueOut",
)

#: Width (cm) of the ramp that splits a symmetric gesture into the speaker's two halves.
SIDE_RAMP_CM = 1.2
#: Ridge term (cm per unit weight): some combinations of the shapes cancel (on the bundled
#: head's points the 17 active shapes span only 16 directions, and 3 more are weak: singular
#: values under 1 mm), so the plain fit has directions of (almost) no error; a penalty of
#: 0.1 mm per unit weight picks the smallest weights among the equally good fits (on the test
#: sentences it changes the mean per-frame RMS error by under 0.001 mm).
RIDGE_CM = 0.01
#: :attr:`ArkitShapes.origin` of a MakeHuman face unit, of a generator gesture, of no shape.
FACE_UNIT, GENERATOR, NO_SHAPE = "makehuman-face-unit", "festvis-generator", "none"


@dataclass(frozen=True)
class ArkitShapes:
    """ARKit-named displacement shapes on a model's points.

    Attributes
    ----------
    neutral
        The neutral face's points (P, 3), cm: every weight 0.
    shapes
        (52, P, 3) displacement in cm at weight 1, in :data:`ARKIT_NAMES` order; all zero
        for the shapes the head does not make.
    active
        (52,) bool: which shapes move anything.
    source
        Where the shapes come from (one line, for notes and file headers).
    origin
        (52,) per name, :data:`FACE_UNIT`, :data:`GENERATOR` or :data:`NO_SHAPE`: where that
        shape comes from.
    """

    neutral: np.ndarray
    shapes: np.ndarray
    active: np.ndarray
    source: str
    origin: tuple[str, ...] = (NO_SHAPE,) * len(ARKIT_NAMES)


@dataclass(frozen=True)
class ArkitCurves:
    """ARKit weights per frame with the fitting error.

    Attributes
    ----------
    times
        Frame times (s), (T,).
    weights
        (T, 52) in 0..1, columns in :data:`ARKIT_NAMES` order.
    rms_mm, max_mm
        Per frame, the RMS and the largest point distance (mm) between the head's points
        and the fitted ARKit face.
    source, origin
        As :class:`ArkitShapes`' (where the shapes came from).
    """

    times: np.ndarray
    weights: np.ndarray
    rms_mm: np.ndarray
    max_mm: np.ndarray
    source: str
    origin: tuple[str, ...] = (NO_SHAPE,) * len(ARKIT_NAMES)


def _side_weights(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    left = np.clip(0.5 + x / SIDE_RAMP_CM, 0.0, 1.0)
    return left, 1.0 - left


@lru_cache(maxsize=1)
def generator_shapes() -> ArkitShapes:
    """ARKit shapes of the bundled generic head made by its articulatory generator alone.

    Twelve shapes, each from one gesture (see the module docstring for the ones used as
    fallbacks; ``jawOpen``, ``mouthClose``, ``mouthFunnel``, ``mouthPucker``,
    ``mouthStretchLeft/Right`` and ``mouthRollLower`` are the jaw rotation, closure,
    protrusion, narrowing, spreading and tuck gestures). :func:`bundled_shapes` replaces those
    that have a MakeHuman face unit by the face unit.
    """
    from ..model.generic.articulation import ArticulatoryState, displace
    from ..model.generic.head import generic_corpus

    _, parts = generic_corpus()
    points, states = parts["points"], parts["states"]
    fields_ = parts["fields"].rows(points.vertex)  # the generator's gesture fields
    rest = points.rest
    names = [f.name for f in fields(ArticulatoryState)]
    values = {g: np.array([getattr(s, g) for s in states.values()]) for g in names}

    def gesture(name: str, sign: float) -> np.ndarray:
        extent = float(np.max(sign * values[name]))
        if extent <= 0:
            return np.zeros_like(rest)
        return displace(fields_, replace(ArticulatoryState(), **{name: sign * extent})) - rest

    left, right = _side_weights(rest[:, 0])
    # 1 on the upper lip side, 0 on the lower, 0.5 at the commissures
    upper = np.where(points.side > 0, 1.0, np.where(points.side < 0, 0.0, 0.5))[:, None]
    opening = gesture("closure_mm", -1.0)
    table = {
        "jawOpen": gesture("jaw_deg", 1.0),
        "jawForward": gesture("jaw_advance_mm", 1.0),
        "mouthClose": gesture("closure_mm", 1.0),
        "mouthFunnel": gesture("protrusion_mm", 1.0),
        "mouthPucker": gesture("spreading_mm", -1.0),
        "mouthRollLower": gesture("tuck_mm", 1.0),
    }
    stretch = gesture("spreading_mm", 1.0)
    for side, w in (("Left", left), ("Right", right)):
        table[f"mouthStretch{side}"] = stretch * w[:, None]
        table[f"mouthUpperUp{side}"] = opening * upper * w[:, None]
        table[f"mouthLowerDown{side}"] = opening * (1.0 - upper) * w[:, None]
    shapes = np.zeros((len(ARKIT_NAMES), *rest.shape))
    for name, d in table.items():
        shapes[ARKIT_NAMES.index(name)] = d
    active = np.abs(shapes).reshape(len(ARKIT_NAMES), -1).max(axis=1) > 1e-9
    origin = tuple(GENERATOR if a else NO_SHAPE for a in active)
    return ArkitShapes(neutral=np.asarray(rest, dtype=float), shapes=shapes, active=active,
                       source="festvis's articulatory generator (the gestures that made the "
                              "generic head's corpus)", origin=origin)


@lru_cache(maxsize=1)
def bundled_shapes() -> ArkitShapes:
    """The ARKit shapes of the bundled generic head: its face units, else generator gestures.

    A shape whose ARKit name is a MakeHuman face unit of the head's extract is that unit's
    displacement (cm, at full weight) at the model points' vertices; a shape without one is
    :func:`generator_shapes`' gesture, where it has one; the rest are zero.
    """
    from ..model.generic.makehuman import load_source
    from ..model.generic.points import head_points

    gen = generator_shapes()
    points = head_points()
    units = load_source().units
    if not np.array_equal(points.rest, gen.neutral):
        raise ModelError("the generic head's points are not its generator's rest points")
    shapes = gen.shapes.copy()
    origin = list(gen.origin)
    for name, d in units.items():
        k = ARKIT_NAMES.index(name)
        shapes[k] = d[points.vertex]
        origin[k] = FACE_UNIT
    active = np.abs(shapes).reshape(len(ARKIT_NAMES), -1).max(axis=1) > 1e-9
    origin = [o if a else NO_SHAPE for o, a in zip(origin, active, strict=True)]
    n_unit, n_gen = origin.count(FACE_UNIT), origin.count(GENERATOR)
    return ArkitShapes(neutral=gen.neutral, shapes=shapes, active=active,
                       source=f"{n_unit} MakeHuman face units on the head's mesh (CC0, "
                              f"ARKit-named) and {n_gen} festvis articulatory-generator "
                              "gestures where no face unit exists", origin=tuple(origin))


def shapes_for(model) -> ArkitShapes:
    """The ARKit shapes for ``model``'s points (:func:`bundled_shapes`).

    Raises
    ------
    ModelError
        If the model's points are not the bundled generic head's.
    """
    from ..model import load_model
    from ..model.generic.points import make_points

    why = None
    if tuple(model.point_names) != tuple(make_points().names):
        why = f"this model has {model.n_points} other points"
    else:
        generic = load_model()
        if not (np.allclose(model.mean, generic.mean, atol=1e-6)
                and np.allclose(model.basis, generic.basis, atol=1e-6)):
            why = "this model's points differ from it (an individualized or rebuilt head)"
    if why is not None:
        raise ModelError("ARKit curves are fitted on the bundled generic head (its ARKit "
                         "shapes are its MakeHuman face units and generator gestures on its "
                         f"own points); {why}")
    return bundled_shapes()


def tongue_out(model, alpha: np.ndarray, tongue: np.ndarray) -> np.ndarray:
    """ARKit ``tongueOut`` (T,) in 0..1 from the tongue channels (T, 4) mm at ``alpha``.

    The tip's advance past the upper incisors' edge over the advance the ``tongueOut`` face
    unit gives it at full weight (see the module docstring); zeros for a model without a
    tongue rig, or whose mesh is not the bundled head's.
    """
    rig = getattr(model, "tongue_rig", None)
    alpha = np.asarray(alpha, dtype=float)
    out = np.zeros(len(alpha))
    if rig is None:
        return out
    from ..model.generic.makehuman import load_source

    unit = load_source().units["tongueOut"]
    ref = int(rig.reference[0])
    tip = int(rig.vertices[ref])
    if tip >= len(unit) or unit[tip, 2] <= 0:
        return out
    z = (model.render_mean[tip, 2] + alpha @ model.render_basis[:, tip, 2]
         + np.asarray(tongue, dtype=float) @ rig.basis[:, ref, 2])
    if "upper_incisor" not in model.landmarks:
        return out
    edge = float(model.mean[model.landmarks["upper_incisor"], 2])  # the incisors' edge
    full = float(model.render_mean[tip, 2] + unit[tip, 2])
    return np.clip((z - edge) / max(full - edge, 1e-6), 0.0, 1.0)


def fit_arkit(model, alpha: np.ndarray, times: np.ndarray,
              shapes: ArkitShapes | None = None,
              tongue: np.ndarray | None = None) -> ArkitCurves:
    """Fit the ARKit weights (0..1) to the head's points at every frame.

    Parameters
    ----------
    model
        The articulatory model (its points ``p_mean + M alpha``).
    alpha
        (T, 6) articulatory parameters per frame.
    times
        (T,) frame times in s.
    shapes
        The shapes (default: :func:`shapes_for` the model).
    tongue
        (T, 4) tongue channels in mm (:attr:`festvis.curves.Curves.tongue`): they give
        ``tongueOut`` (:func:`tongue_out`); ``None`` leaves it 0.
    """
    from scipy.optimize import lsq_linear

    shapes = shapes_for(model) if shapes is None else shapes
    act = np.flatnonzero(shapes.active)
    a = shapes.shapes[act].reshape(len(act), -1).T  # (3P, K)
    a_ridge = np.vstack([a, RIDGE_CM * np.eye(len(act))])
    alpha = np.asarray(alpha, dtype=float)
    n = len(alpha)
    weights = np.zeros((n, len(ARKIT_NAMES)))
    rms = np.zeros(n)
    worst = np.zeros(n)
    for k in range(n):
        target = (model.points(alpha[k]) - shapes.neutral).reshape(-1)
        res = lsq_linear(a_ridge, np.concatenate([target, np.zeros(len(act))]),
                         bounds=(0.0, 1.0), method="bvls")
        w = np.clip(res.x, 0.0, 1.0)
        weights[k, act] = w
        resid = (a @ w - target).reshape(-1, 3)
        dist = np.linalg.norm(resid, axis=1) * 10.0
        rms[k] = float(np.sqrt(np.mean(dist**2)))
        worst[k] = float(dist.max())
    if tongue is not None:
        weights[:, ARKIT_NAMES.index("tongueOut")] = tongue_out(model, alpha, tongue)
    return ArkitCurves(times=np.asarray(times, dtype=float), weights=weights, rms_mm=rms,
                       max_mm=worst, source=shapes.source,
                       origin=shapes.origin)


def arkit_csv(curves: ArkitCurves) -> str:
    """``frame,time,<52 ARKit names>,fit_rms_mm,fit_max_mm`` as CSV text."""
    lines = [",".join(["frame", "time", *ARKIT_NAMES, "fit_rms_mm", "fit_max_mm"])]
    for k, t in enumerate(curves.times):
        row = [str(k), f"{t:.6f}", *(f"{v:.6f}" for v in curves.weights[k]),
               f"{curves.rms_mm[k]:.4f}", f"{curves.max_mm[k]:.4f}"]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def arkit_json(curves: ArkitCurves, fps: float) -> str:
    """The ARKit curves as a JSON document (weights per frame, names in ARKit's order)."""
    import json

    doc = {
        "format": "festvis-arkit-curves", "version": 1, "fps": float(fps),
        "n_frames": len(curves.times), "names": list(ARKIT_NAMES),
        "shapes": curves.source,
        "shape_origin": dict(zip(ARKIT_NAMES, curves.origin, strict=True)),
        "times": [round(float(t), 6) for t in curves.times],
        "weights": [[round(float(v), 6) for v in row] for row in curves.weights],
        "fit_rms_mm": [round(float(v), 4) for v in curves.rms_mm],
        "fit_max_mm": [round(float(v), 4) for v in curves.max_mm],
    }
    return json.dumps(doc, indent=1) + "\n"
