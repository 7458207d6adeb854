"""What a model says about itself: variance, errors, and what each parameter means."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ModelError
from .articulatory import ArticulatoryModel
from .guided_pca import GuidedPCAResult
from .measures import MEASURES, measure
from .tongue_rig import LIMITS

#: Extra position (mm) that shows what lar1 means (not among the lip/jaw measures).
POSITIONS: tuple[str, ...] = ("larynx_height_mm",)


def articulator_positions(model: ArticulatoryModel, points: np.ndarray) -> dict[str, np.ndarray]:
    """Larynx height (mm) of frames of points (..., P, 3).

    ``larynx_height_mm``: mean height of the larynx group relative to the nose root; left out
    when the model lacks the group or the landmark.
    """
    pts = np.asarray(points, dtype=np.float64)
    out: dict[str, np.ndarray] = {}
    lm = model.landmarks
    if "larynx" in model.groups and "nose_root" in lm:
        out["larynx_height_mm"] = (pts[..., model.groups["larynx"], 1].mean(axis=-1)
                                   - pts[..., lm["nose_root"], 1]) * 10.0
    return out


def parameter_correlations(model: ArticulatoryModel,
                           points: np.ndarray | None = None) -> dict[str, dict[str, float]]:
    """Pearson r of each parameter with each measure (and position) over the corpus visemes.

    Parameters
    ----------
    model : ArticulatoryModel
    points : (N, P, 3), optional
        The shapes to measure (default: the model's reconstruction of its visemes).

    Returns
    -------
    dict parameter -> measure -> r (NaN where a measure does not vary).
    """
    pts = model.points(model.viseme_alpha) if points is None else points
    meas = measure(model, pts)
    meas.update(articulator_positions(model, pts))
    out: dict[str, dict[str, float]] = {}
    for j, p in enumerate(model.PARAMS):
        a = model.viseme_alpha[:, j]
        row = {}
        for name in meas:
            m = meas[name]
            ok = np.std(a) > 0 and np.std(m) > 0
            row[name] = float(np.corrcoef(a, m)[0, 1]) if ok else float("nan")
        out[p] = row
    return out


def model_report(model: ArticulatoryModel,
                 result: GuidedPCAResult | None = None) -> dict[str, Any]:
    """A JSON-able summary: parameters, variance, errors per viseme, correlations, measures."""
    rep: dict[str, Any] = {
        "source": model.metadata.get("source", ""),
        "synthetic": model.synthetic,
        "n_points": model.n_points,
        "n_render_vertices": model.n_vertices,
        "n_faces": len(model.faces),
        "parameters": list(model.PARAMS),
        "guides": dict(model.guides),
        "variance_explained": {p: float(v) for p, v in
                               zip(model.PARAMS, model.variance_explained, strict=True)},
        "variance_explained_total": float(np.sum(model.variance_explained)),
        "rms_error_mm": {lab: float(e) for lab, e in
                         zip(model.viseme_labels, model.rms_error_mm, strict=True)},
    }
    rig = model.tongue_rig
    rep["tongue"] = None if rig is None else {
        "channels": list(rig.channels), "unit": "mm", "n_vertices": len(rig.vertices),
        "limits_cm": {n: float(v) for n, v in zip(LIMITS, rig.limits, strict=True)}}
    if result is not None:
        rep["max_error_mm"] = {lab: float(e) for lab, e in
                               zip(model.viseme_labels, result.max_error_mm, strict=True)}
    try:
        rep["correlations"] = parameter_correlations(model)
        meas = measure(model, model.points(model.viseme_alpha))
        rep["measures_mm"] = {lab: {k: float(meas[k][i]) for k in MEASURES}
                              for i, lab in enumerate(model.viseme_labels)}
    except ModelError as exc:
        rep["measures_unavailable"] = exc.message
    return rep
