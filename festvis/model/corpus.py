"""A viseme corpus: N visemes x P named points x (x, y, z) in cm, with point groups.

This is what guided PCA needs (see :mod:`festvis.model.guided_pca`) and what
:mod:`festvis.model.corpus_io` reads from the text import format.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ModelError
from .guided_pca import PARAMS

#: The guide group of each parameter when a corpus does not say otherwise.
DEFAULT_GUIDES: dict[str, str] = {
    "jaw1": "jaw", "lips1": "lips", "lips2": "lips", "lips3": "lips", "jaw2": "jaw",
    "lar1": "larynx",
}
#: Default sign conventions: positive alpha moves the guide points on average along this axis
#: (jaw1 positive = jaw lowered, lips1 positive = lips forward, lar1 positive = larynx up).
DEFAULT_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "jaw1": (0.0, -1.0, 0.0), "lips1": (0.0, 0.0, 1.0), "lips2": (0.0, -1.0, 0.0),
    "lips3": (0.0, 0.0, -1.0), "jaw2": (0.0, 0.0, 1.0), "lar1": (0.0, 1.0, 0.0),
}


@dataclass(frozen=True, eq=False)
class Corpus:
    """A corpus of visemes.

    Attributes
    ----------
    labels : tuple[str, ...]
        Viseme labels (``"a:"``, ``"aka"``, ``"_"``...), unique.
    point_names : tuple[str, ...]
        Names of the P points, unique.
    data : ndarray (N, P, 3)
        Coordinates in cm, origin at the nose root, x left, y up, z forward.
    groups : dict[str, ndarray]
        Point groups, name -> sorted index array.
    guides : dict[str, str]
        Parameter name -> the group that guides it (all six parameters).
    landmarks : dict[str, int]
        Named points for the measures (may be empty).
    directions : dict[str, tuple[float, float, float]]
        Sign convention of each parameter (see :data:`DEFAULT_DIRECTIONS`).
    triangles : ndarray (F, 3) int or None
        Optional triangulation of the points.
    uv : ndarray (P, 2) or None
        Optional texture coordinates of the points.
    texture : ndarray (H, W, 3) uint8 or None
        Optional texture image.
    metadata : dict
        ``name``, ``source``, ``synthetic``, ``units``, ...
    """

    labels: tuple[str, ...]
    point_names: tuple[str, ...]
    data: np.ndarray
    groups: dict[str, np.ndarray]
    guides: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_GUIDES))
    landmarks: dict[str, int] = field(default_factory=dict)
    directions: dict[str, tuple[float, float, float]] = field(
        default_factory=lambda: dict(DEFAULT_DIRECTIONS))
    triangles: np.ndarray | None = None
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n, p = len(self.labels), len(self.point_names)
        if self.data.shape != (n, p, 3):
            raise ModelError(f"corpus data has shape {self.data.shape}, expected ({n}, {p}, 3)",
                             file=self.metadata.get("path"))
        for name in PARAMS:
            g = self.guides.get(name)
            if g is None:
                raise ModelError(f"no guide group for parameter {name}",
                                 file=self.metadata.get("path"))
            if g not in self.groups:
                raise ModelError(f"parameter {name} is guided by group {g!r}, which the corpus "
                                 f"does not define (groups: {', '.join(sorted(self.groups))})",
                                 file=self.metadata.get("path"))

    def index(self, label: str) -> int:
        """Row of viseme ``label``."""
        return self.labels.index(label)
