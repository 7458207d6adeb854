"""ARKit blendshape curves: the head's motion fitted with the 52 ARKit-named shapes.

Avatars rigged for Apple's ARKit face tracking (and the tools that emit its curves, such as
NVIDIA Audio2Face-3D) are driven by 52 named blendshape weights in 0..1. This module
expresses festvis's motion in them: at every frame the displacement of the head's model
points from the neutral face, ``p(alpha_t) - p_neutral``, is fitted by a non-negative
combination of the ARKit shapes with every weight bounded to 0..1 (bounded least squares,
:func:`scipy.optimize.lsq_linear`, with a small ridge term, :data:`RIDGE_CM`); what the
shapes cannot express is the fitting error, reported per frame (RMS and maximum over the
points, mm).

Which shapes. The bundled head is the synthetic generic head; festvis does not (yet) ship
ARKit face units on its mesh. The shapes here are therefore made by the same articulatory
generator that made the head's corpus (:mod:`festvis.model.generic.articulation`), each
from one of its physical gestures, on the model's own points; a weight of 1 is the largest
excursion of that gesture among the corpus visemes (so the corpus stays within 0..1):

==================  ===========================================================
jawOpen             jaw rotation about the condyle axis (opening)
jawForward          jaw advance
mouthClose          lip closure independent of the jaw (lips together)
mouthFunnel         lip protrusion
mouthPucker         narrowing of the mouth (negative spreading: rounding)
mouthStretchL/R     spreading of the commissures, the speaker's left / right half
mouthRollLower      lower-lip tuck under the upper incisors (f, v)
mouthUpperUpL/R     the upper lip's share of lip opening beyond the jaw, per half
mouthLowerDownL/R   the lower lip's share of lip opening beyond the jaw, per half
==================  ===========================================================

"Left" is the speaker's left (festvis's +x), as in ARKit, where ``eyeBlinkLeft`` closes
the subject's left eye. The halves are split by a linear ramp 1.2 cm wide across the
midline, so a left and right weight of the same value give the symmetric gesture. The
other 39 names (eyes, brows, cheeks, nose, tongue, jaw and mouth sideways, smile, frown,
dimple, press, shrug, upper roll) are regions or movements this head does not make: their
curves are 0. The larynx moves in festvis and has no ARKit shape: it is part of the error.

Only the bundled generic head itself can be fitted so (the shapes and the neutral face are
its generator's); another model, individualized or built from a corpus, is refused with an
error that says why.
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
#: Ridge term (cm per unit weight): opposite shapes (mouthPucker against the two
#: mouthStretch halves, mouthClose against the lip-opening shapes) cancel exactly, so the
#: plain fit has directions of no error; a penalty of 0.1 mm per unit weight picks the
#: smallest weights among the equally good fits (it adds at most ~0.01 mm to the error).
RIDGE_CM = 0.01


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
    """

    neutral: np.ndarray
    shapes: np.ndarray
    active: np.ndarray
    source: str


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
    """

    times: np.ndarray
    weights: np.ndarray
    rms_mm: np.ndarray
    max_mm: np.ndarray
    source: str


def _side_weights(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    left = np.clip(0.5 + x / SIDE_RAMP_CM, 0.0, 1.0)
    return left, 1.0 - left


@lru_cache(maxsize=1)
def generator_shapes() -> ArkitShapes:
    """The ARKit shapes of the bundled generic head, made by its articulatory generator."""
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
    return ArkitShapes(neutral=np.asarray(rest, dtype=float), shapes=shapes, active=active,
                       source="festvis's articulatory generator (the gestures that made the "
                              "generic head's corpus); no ARKit face units on the mesh")


def shapes_for(model) -> ArkitShapes:
    """The ARKit shapes for ``model``'s points.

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
                         f"shapes are made by its own articulatory generator); {why}")
    return generator_shapes()


def fit_arkit(model, alpha: np.ndarray, times: np.ndarray,
              shapes: ArkitShapes | None = None) -> ArkitCurves:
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
    return ArkitCurves(times=np.asarray(times, dtype=float), weights=weights, rms_mm=rms,
                       max_mm=worst, source=shapes.source)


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
        "times": [round(float(t), 6) for t in curves.times],
        "weights": [[round(float(v), 6) for v in row] for row in curves.weights],
        "fit_rms_mm": [round(float(v), 4) for v in curves.rms_mm],
        "fit_max_mm": [round(float(v), 4) for v in curves.max_mm],
    }
    return json.dumps(doc, indent=1) + "\n"
