"""The articulatory head model ``p = p_mean + M alpha`` with its render mesh."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import ModelError
from .guided_pca import PARAMS
from .render_binding import RenderBinding
from .tongue_rig import TongueRig


@dataclass(frozen=True, eq=False)
class ArticulatoryModel:
    """A head model: mean shape, six linear articulatory predictors, visemes and a render mesh.

    Coordinates are in cm, origin at the nose root, x to the speaker's left, y up, z forward.

    Attributes
    ----------
    mean : ndarray (P, 3)
        Mean shape ``p_mean`` (cm).
    basis : ndarray (6, P, 3)
        The predictors ``m_1 .. m_6`` (cm per unit alpha), in the order of :attr:`PARAMS`.
    viseme_labels : tuple[str, ...]
        Corpus viseme labels: sustained vowels by SAMPA (``"a:"``, ``"@"``), consonants in
        context as ``ctx + C + ctx`` (``"aka"``, ``"uSu"``), rest position ``"_"``.
    viseme_alpha : ndarray (N, 6)
        The parameters of every corpus viseme.
    point_names : tuple[str, ...]
        Name of each of the P points.
    groups : dict[str, ndarray]
        Point groups (name -> sorted index array), e.g. ``"jaw"``, ``"lips"``, ``"larynx"``.
    landmarks : dict[str, int]
        Named points the measures use (``"nose_root"``, ``"upper_incisor"``,
        ``"lip_upper_inner_mid"``...), name -> point index.
    guides : dict[str, str]
        Which point group guided each parameter.
    faces : ndarray (F, 3) int32
        Render triangles, counter-clockwise seen from outside.
    uv : ndarray (V, 2) float
        Texture coordinates of the render vertices (0..1, v up).
    texture : ndarray (H, W, 3) uint8
        The texture image, row 0 at the top (v = 1).
    binding : RenderBinding
        How render vertices follow the points.
    variance_explained : ndarray (6,)
        Fraction of corpus variance explained by each parameter.
    rms_error_mm : ndarray (N,)
        Reconstruction error of each corpus viseme (RMS over points, mm).
    metadata : dict
        ``source``, ``synthetic``, ``units``, ``festvis_version``, ``format_version``, ...
    tongue_rig : TongueRig or None
        The linear basis that moves the tongue vertices with the tongue channels
        (:mod:`festvis.tongue`); ``None``: the tongue follows the jaw only (neutral).
    fixed_vertices : ndarray (V,) bool or None
        Render vertices that no articulatory parameter moves: the skull and what is
        fixed to it (scalp, ears, eyeballs, upper teeth), the shoulders. The mean shape
        places them as the binding says (an individualized head carries them along),
        but :attr:`render_basis` is zero there, so that articulation leaves them
        exactly where they are (and a renderer may draw them once per video). ``None``:
        every render vertex follows the points' motion.
    """

    mean: np.ndarray
    basis: np.ndarray
    viseme_labels: tuple[str, ...]
    viseme_alpha: np.ndarray
    point_names: tuple[str, ...]
    groups: dict[str, np.ndarray]
    landmarks: dict[str, int]
    guides: dict[str, str]
    faces: np.ndarray
    uv: np.ndarray
    texture: np.ndarray
    binding: RenderBinding
    variance_explained: np.ndarray
    rms_error_mm: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)
    tongue_rig: TongueRig | None = None
    fixed_vertices: np.ndarray | None = None

    PARAMS = PARAMS

    # ------------------------------------------------------------------ sizes
    @property
    def n_points(self) -> int:
        """Number of model points P."""
        return int(self.mean.shape[0])

    @property
    def n_vertices(self) -> int:
        """Number of render vertices V."""
        return self.binding.n_vertices

    @property
    def synthetic(self) -> bool:
        """True when the model was made from a synthetic (generated) corpus."""
        return bool(self.metadata.get("synthetic", False))

    # ------------------------------------------------------------------ geometry
    def points(self, alpha: np.ndarray) -> np.ndarray:
        """Model points ``p_mean + M alpha``.

        Parameters
        ----------
        alpha : array (..., 6)

        Returns
        -------
        ndarray (..., P, 3) in cm.
        """
        a = self._check_alpha(alpha)
        return self.mean + np.tensordot(a, self.basis, axes=(-1, 0))

    @cached_property
    def render_mean(self) -> np.ndarray:
        """Render vertices of the mean shape (V, 3), cm."""
        return self.binding.apply(self.mean)

    @cached_property
    def render_basis(self) -> np.ndarray:
        """Render-vertex predictors (6, V, 3): how each parameter moves each vertex
        (exactly zero at the :attr:`fixed_vertices`)."""
        basis = self.binding.apply_linear(self.basis)
        if self.fixed_vertices is not None:
            basis[:, self.fixed_vertices] = 0.0
        return basis

    @property
    def n_channels(self) -> int:
        """Channels the render mesh follows: the six parameters, plus the tongue's with a rig."""
        return len(PARAMS) + (len(self.tongue_rig.channels) if self.tongue_rig else 0)

    @cached_property
    def channel_basis(self) -> np.ndarray:
        """Render-vertex predictors of every channel (n_channels, V, 3), cm per unit.

        The six parameters' :attr:`render_basis`, then the tongue rig's (cm per mm).
        """
        if self.tongue_rig is None:
            return self.render_basis
        return np.concatenate([self.render_basis,
                               self.tongue_rig.full_basis(self.n_vertices)])

    def render_vertices(self, alpha: np.ndarray) -> np.ndarray:
        """Render-mesh vertices for parameters ``alpha`` (..., 6) -> (..., V, 3) in cm.

        One matrix product per frame: ``render_mean + render_basis . alpha``. ``alpha``
        may also hold all :attr:`n_channels` (the six, then the tongue channels in mm).
        """
        a = np.asarray(alpha, dtype=np.float64)
        if a.shape[-1:] == (self.n_channels,) and self.tongue_rig is not None:
            return self.render_mean + np.tensordot(a, self.channel_basis, axes=(-1, 0))
        a = self._check_alpha(alpha)
        return self.render_mean + np.tensordot(a, self.render_basis, axes=(-1, 0))

    def render_from_points(self, points: np.ndarray) -> np.ndarray:
        """Render-mesh vertices (..., V, 3) for arbitrary model points (..., P, 3): a shape.

        Every vertex follows the points through the binding, the :attr:`fixed_vertices`
        too (an individualized shape carries them along); :meth:`render_vertices` of
        parameters leaves those where the mean shape puts them.
        """
        return self.binding.apply(points)

    def fit_alpha(self, points: np.ndarray) -> np.ndarray:
        """Least-squares parameters (..., 6) whose model points are closest to ``points``."""
        pts = np.asarray(points, dtype=np.float64)
        m = self.basis.reshape(len(PARAMS), -1).T  # (3P, 6)
        d = (pts - self.mean).reshape(*pts.shape[:-2], -1)
        sol, *_ = np.linalg.lstsq(m, d.reshape(-1, m.shape[0]).T, rcond=None)
        return sol.T.reshape(*pts.shape[:-2], len(PARAMS))

    # ------------------------------------------------------------------ visemes
    @cached_property
    def _label_index(self) -> dict[str, int]:
        return {lab: i for i, lab in enumerate(self.viseme_labels)}

    def has_viseme(self, label: str) -> bool:
        """Whether the corpus has a viseme called ``label``."""
        return label in self._label_index

    def alpha_of(self, label: str) -> np.ndarray:
        """Parameters (6,) of corpus viseme ``label``.

        Raises
        ------
        ModelError
            If the model has no such viseme (the message lists a few that exist).
        """
        try:
            return self.viseme_alpha[self._label_index[label]].copy()
        except KeyError:
            shown = ", ".join(self.viseme_labels[:12])
            more = "..." if len(self.viseme_labels) > 12 else ""
            raise ModelError(f"the model has no viseme {label!r}; it has {shown}{more}",
                             file=self.metadata.get("path")) from None

    def viseme_points(self, label: str) -> np.ndarray:
        """Model points (P, 3) of corpus viseme ``label`` (its reconstruction)."""
        return self.points(self.alpha_of(label))

    def landmark(self, name: str) -> int:
        """Index of landmark ``name``; ModelError if the model lacks it."""
        try:
            return self.landmarks[name]
        except KeyError:
            raise ModelError(f"the model has no landmark {name!r} (needed for measures); "
                             f"it has {', '.join(sorted(self.landmarks)) or 'none'}",
                             file=self.metadata.get("path")) from None

    def _check_alpha(self, alpha: np.ndarray) -> np.ndarray:
        a = np.asarray(alpha, dtype=np.float64)
        if a.shape[-1:] != (len(PARAMS),):
            raise ValueError(f"alpha must have shape (..., {len(PARAMS)}), got {a.shape}")
        return a
