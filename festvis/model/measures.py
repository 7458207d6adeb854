"""Geometric measures a phonetician reads off a face, computed from any frame's points.

All measures are in millimetres and use named landmarks of the model (points in cm):

``lip_aperture_mm``
    Vertical opening between the lips: height of the upper inner-lip midpoint above the lower
    inner-lip midpoint (``y`` difference), 0 when the lips touch or press together.
``lip_width_mm``
    Distance between the two lip corners (commissures, outer contour).
``lip_protrusion_mm``
    How far forward the lips are: mean ``z`` of the upper and lower outer-lip midpoints
    (labrale superius / inferius) relative to the nose root.
``jaw_opening_mm``
    Interincisal distance: distance between the upper and the lower incisor points (teeth in
    occlusion give the few mm of overbite/overjet, not 0).
``lowerlip_teeth_mm``
    Distance from the upper incisor edge to the nearest point of the lower lip (the labiodental
    contact of /f v/ brings it to ~0).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .articulatory import ArticulatoryModel

#: Names of the measures, in the order tables list them.
MEASURES: tuple[str, ...] = ("lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm",
                             "jaw_opening_mm", "lowerlip_teeth_mm")

#: Landmarks the measures need (a model without them cannot be measured).
LANDMARKS: tuple[str, ...] = (
    "nose_root", "upper_incisor", "lower_incisor", "lip_upper_inner_mid",
    "lip_lower_inner_mid", "lip_upper_outer_mid", "lip_lower_outer_mid", "lip_corner_left",
    "lip_corner_right",
)
#: The point group holding the lower-lip points.
LOWER_LIP_GROUP = "lower_lip"


def measure(model: ArticulatoryModel, points: np.ndarray) -> dict[str, np.ndarray]:
    """Measure frames of model points.

    Parameters
    ----------
    model : ArticulatoryModel
        Supplies the landmark indices.
    points : array (..., P, 3)
        Points in cm (``model.points(alpha)``, a corpus viseme, an individualized head...).

    Returns
    -------
    dict name -> ndarray (...)
        The measures of :data:`MEASURES`, in mm.

    Raises
    ------
    ModelError
        If the model lacks a landmark or the lower-lip group.
    """
    pts = np.asarray(points, dtype=np.float64)
    lm = {name: pts[..., model.landmark(name), :] for name in LANDMARKS}
    if LOWER_LIP_GROUP not in model.groups:
        from ..errors import ModelError

        raise ModelError(f"the model has no point group {LOWER_LIP_GROUP!r} (needed for "
                         "lowerlip_teeth_mm)", file=model.metadata.get("path"))
    lower = pts[..., model.groups[LOWER_LIP_GROUP], :]
    aperture = np.maximum(lm["lip_upper_inner_mid"][..., 1] - lm["lip_lower_inner_mid"][..., 1],
                          0.0)
    width = np.linalg.norm(lm["lip_corner_left"] - lm["lip_corner_right"], axis=-1)
    protrusion = 0.5 * (lm["lip_upper_outer_mid"][..., 2] + lm["lip_lower_outer_mid"][..., 2]) \
        - lm["nose_root"][..., 2]
    jaw = np.linalg.norm(lm["upper_incisor"] - lm["lower_incisor"], axis=-1)
    ll_teeth = np.linalg.norm(lower - lm["upper_incisor"][..., None, :], axis=-1).min(axis=-1)
    return {
        "lip_aperture_mm": aperture * 10.0,
        "lip_width_mm": width * 10.0,
        "lip_protrusion_mm": protrusion * 10.0,
        "jaw_opening_mm": jaw * 10.0,
        "lowerlip_teeth_mm": ll_teeth * 10.0,
    }


def measure_alpha(model: ArticulatoryModel, alpha: np.ndarray) -> dict[str, np.ndarray]:
    """Measures (mm) of the model's shape for parameters ``alpha`` (..., 6)."""
    return measure(model, model.points(alpha))
