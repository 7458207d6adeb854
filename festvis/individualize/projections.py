"""The neutral model, its 2D projections, and merging two deformed projections back to 3D.

Paper section 3: the base model is first "neutralized" (brought to the rest position
the person has in the photos), then projected orthographically: one frontal projection
``(x, y)`` and the profile projection ``(z, y)`` (a left and a right profile are the
same ``(z, y)`` coordinates seen from either side: which side a photo shows only
decides the image direction, see :mod:`festvis.individualize.landmarks`, and which
points it shows). The two projections are deformed separately (DFFD) and merged:
``x`` from the frontal, ``z`` from the profile, and ``y``, which both give, as their
weighted mean (``y_weight`` = weight of the frontal ``y``, 0.5 by default).

Coordinates in cm, origin at the nose root, x to the speaker's left, y up, z forward.
"""

from __future__ import annotations

import numpy as np

VIEWS = ("front", "profile")
#: Which model axes each view shows, as (horizontal, vertical).
AXES = {"front": (0, 1), "profile": (2, 1)}
REST = "_"


def rest_alpha(model) -> np.ndarray:
    """Parameters (6,) of the rest position: the corpus's ``_`` viseme, else all zeros."""
    if model.has_viseme(REST):
        return model.alpha_of(REST)
    return np.zeros(len(model.PARAMS))


def neutral_points(model) -> np.ndarray:
    """The neutralized base model: its points (P, 3) in the rest position, cm."""
    return model.points(rest_alpha(model))


def project(points: np.ndarray, view: str) -> np.ndarray:
    """Orthographic projection (..., 2) of ``points`` (..., 3): front (x, y), profile (z, y)."""
    try:
        h, v = AXES[view]
    except KeyError:
        raise ValueError(f"unknown view {view!r}; expected one of {VIEWS}") from None
    pts = np.asarray(points, dtype=float)
    return np.stack([pts[..., h], pts[..., v]], axis=-1)


def merge(front: np.ndarray, profile: np.ndarray, y_weight: float = 0.5) -> np.ndarray:
    """Merge a frontal (..., 2) and a profile (..., 2) projection into 3D points (..., 3).

    ``x`` comes from the frontal projection, ``z`` from the profile, ``y`` is
    ``y_weight * y_front + (1 - y_weight) * y_profile``.
    """
    f = np.asarray(front, dtype=float)
    p = np.asarray(profile, dtype=float)
    if f.shape != p.shape or f.shape[-1] != 2:
        raise ValueError(f"projections must both be (..., 2), got {f.shape} and {p.shape}")
    if not 0.0 <= y_weight <= 1.0:
        raise ValueError(f"y_weight must be in 0..1, got {y_weight}")
    y = y_weight * f[..., 1] + (1.0 - y_weight) * p[..., 1]
    return np.stack([f[..., 0], y, p[..., 0]], axis=-1)
