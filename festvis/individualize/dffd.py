"""Dirichlet free-form deformation (DFFD) of a 2D point set (paper section 3.2).

Given *reference points* whose positions before (``source``) and after
(``target``) the deformation are known, DFFD moves every other point by the
Sibson-weighted mean of the displacements of its natural neighbours (equation 8):

    ΔX = Σ_i w_i(X) D_i.

The paper computes the displacements *incrementally*: start with the Voronoi
diagram of the reference points; insert the model points one at a time, each
with the displacement computed from its natural neighbours among the points
inserted so far, so that later points also lean on earlier ones
(:func:`deform_incremental`). The *direct* variant takes every displacement from
the reference points alone (:func:`deform_direct`); it is the Sibson interpolant
of the reference displacements and does not depend on any order. The
incremental result does depend on the insertion order (an inserted point
changes its neighbours' coordinates by less than it gains): see
:func:`order_sensitivity` and ``scripts/individualize_order.py`` for the size.

Edge (frame) points
-------------------
Natural coordinates exist only inside the convex hull of the points that carry
displacements. The paper adds reference points on the edge of each projection
"so that DFFD can work correctly". Besides the edge points marked in the photos,
:func:`frame_points` adds a ring of points around the whole projection (by
default 25 % beyond its bounding box) whose displacement is the least-squares
affine fit of the reference displacements: far from the face the deformation
becomes that affine map (Sibson coordinates reproduce affine functions
exactly), near the face the reference points rule.

All coordinates are in cm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .natural_neighbors import NaturalNeighborInterpolator

__all__ = [
    "Deformation2D",
    "affine_fit",
    "deform_direct",
    "deform_incremental",
    "frame_points",
    "insertion_order",
    "order_sensitivity",
]

ORDERS = ("index", "nearest", "farthest")


@dataclass(frozen=True)
class Deformation2D:
    """A DFFD displacement field of the plane: control points carrying displacements.

    Attributes
    ----------
    control
        (K, 2) control positions in cm before the deformation: the reference
        points, the frame points and (incremental DFFD) every inserted point.
    displacement
        (K, 2) their displacements in cm.
    n_reference
        How many of the first control points are reference points (the frame
        points follow them, then the inserted points).
    """

    control: np.ndarray
    displacement: np.ndarray
    n_reference: int

    def interpolator(self) -> NaturalNeighborInterpolator:
        """The natural-neighbour interpolator over the control points (cached)."""
        cached = self.__dict__.get("_interp")
        if cached is None:
            cached = NaturalNeighborInterpolator(self.control)
            object.__setattr__(self, "_interp", cached)
        return cached

    def displacements(self, points: np.ndarray) -> np.ndarray:
        """Displacements (M, 2) in cm at ``points`` (M, 2): Σ w_i D_i over the controls.

        Raises
        ------
        OutsideHullError
            For a point outside the frame (the control points' convex hull).
        """
        return self.interpolator()(self.displacement, np.asarray(points, dtype=float))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The deformed positions (..., 2) of ``points`` (..., 2), in cm."""
        pts = np.asarray(points, dtype=float)
        flat = pts.reshape(-1, 2)
        return (flat + self.displacements(flat)).reshape(pts.shape)


def affine_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares affine map ``target ≈ source @ A.T + b``.

    Parameters
    ----------
    source, target
        (R, 2) corresponding points, R >= 3 and not all collinear.

    Returns
    -------
    A, b
        (2, 2) matrix and (2,) offset.
    """
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    design = np.concatenate([src, np.ones((len(src), 1))], axis=1)
    coef, *_ = np.linalg.lstsq(design, dst, rcond=None)
    return coef[:2].T, coef[2]


def frame_points(points: np.ndarray, margin: float = 0.25, per_side: int = 3) -> np.ndarray:
    """A rectangle of points around ``points`` (N, 2), ``margin`` × its size beyond it.

    Returns (4 * per_side, 2) positions in cm: the corners and ``per_side - 1``
    evenly spaced points on each side.
    """
    pts = np.asarray(points, dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * np.maximum(hi - lo, 1e-6 * max(1.0, float(np.abs(pts).max())))
    lo, hi = lo - pad, hi + pad
    t = np.arange(per_side) / per_side
    bottom = np.stack([lo[0] + t * (hi[0] - lo[0]), np.full(per_side, lo[1])], axis=1)
    right = np.stack([np.full(per_side, hi[0]), lo[1] + t * (hi[1] - lo[1])], axis=1)
    top = np.stack([hi[0] - t * (hi[0] - lo[0]), np.full(per_side, hi[1])], axis=1)
    left = np.stack([np.full(per_side, lo[0]), hi[1] - t * (hi[1] - lo[1])], axis=1)
    return np.concatenate([bottom, right, top, left])


def _controls(source: np.ndarray, target: np.ndarray, points: np.ndarray, margin: float | None,
              around: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 2:
        raise ValueError(f"source and target must both be (R, 2), got {src.shape}, {dst.shape}")
    if len(src) < 3:
        raise ValueError("DFFD needs at least three reference points")
    disp = dst - src
    if margin is None:
        return src, disp
    extent = [src, np.asarray(points, dtype=float).reshape(-1, 2)]
    if around is not None:
        extent.append(np.asarray(around, dtype=float).reshape(-1, 2))
    frame = frame_points(np.concatenate(extent), margin)
    A, b = affine_fit(src, dst)
    frame_disp = frame @ A.T + b - frame
    return np.concatenate([src, frame]), np.concatenate([disp, frame_disp])


def deform_direct(source: np.ndarray, target: np.ndarray, points: np.ndarray, *,
                  margin: float | None = 0.25, around: np.ndarray | None = None,
                  ) -> tuple[np.ndarray, Deformation2D]:
    """DFFD with every displacement taken from the reference points alone.

    Parameters
    ----------
    source, target
        (R, 2) reference points before and after, in cm.
    points
        (N, 2) points to move, in cm.
    margin
        Frame margin (see :func:`frame_points`); ``None`` for no frame, in which
        case every point must lie inside the reference points' convex hull.
    around
        (M, 2) further points the field will be asked about (a render mesh, other
        shapes); the frame is put around them too.

    Returns
    -------
    moved, deformation
        (N, 2) deformed points and the field (reference and frame controls).
    """
    control, disp = _controls(source, target, points, margin, around)
    field = Deformation2D(control, disp, len(source))
    return field(points), field


def insertion_order(source: np.ndarray, points: np.ndarray, order: str | Sequence[int] = "index",
                    ) -> np.ndarray:
    """The order in which incremental DFFD inserts ``points`` (N, 2).

    ``"index"``: as given (the paper's, as far as it says); ``"nearest"``: closest to
    a reference point first; ``"farthest"``: farthest first; or an explicit
    permutation of ``range(N)``.
    """
    n = len(points)
    if isinstance(order, str):
        if order == "index":
            return np.arange(n)
        if order not in ORDERS:
            raise ValueError(f"unknown insertion order {order!r}; expected one of {ORDERS}")
        from scipy.spatial import cKDTree

        dist, _ = cKDTree(np.asarray(source, dtype=float)).query(np.asarray(points, dtype=float))
        ranked = np.argsort(dist, kind="stable")
        return ranked if order == "nearest" else ranked[::-1].copy()
    perm = np.asarray(order, dtype=int)
    if perm.shape != (n,) or not np.array_equal(np.sort(perm), np.arange(n)):
        raise ValueError(f"order must be a permutation of range({n})")
    return perm


def deform_incremental(source: np.ndarray, target: np.ndarray, points: np.ndarray, *,
                       order: str | Sequence[int] = "index", margin: float | None = 0.25,
                       around: np.ndarray | None = None) -> tuple[np.ndarray, Deformation2D]:
    """DFFD inserting the points one by one, as the paper describes.

    Each point, in ``order``, gets ΔX = Σ w_i D_i over its natural neighbours
    among the control points so far (reference points, frame, earlier points)
    and then joins the control points with that displacement. A point that
    coincides with a control point (a model point that is a reference point, or
    two model points with the same projection) takes its displacement and is
    not inserted twice.

    Parameters
    ----------
    source, target, points, margin, around
        As for :func:`deform_direct`.
    order
        See :func:`insertion_order`.

    Returns
    -------
    moved, deformation
        (N, 2) deformed points and the field whose controls include every
        inserted point, so that it moves other point sets (the visemes)
        consistently with this one.
    """
    pts = np.asarray(points, dtype=float)
    control, disp = _controls(source, target, pts, margin, around)
    from scipy.spatial import Delaunay

    n_ctrl = len(control)
    ctrl = np.concatenate([control, np.zeros_like(pts)])
    dsp = np.concatenate([disp, np.zeros_like(pts)])
    out = np.empty_like(pts)
    interp = NaturalNeighborInterpolator(control)  # checks the references are distinct
    tri = Delaunay(control, incremental=True)
    for k in insertion_order(source, pts, order):
        x = pts[k]
        coords = interp.coordinates(x)
        d = coords.weights @ dsp[coords.neighbors]
        out[k] = x + d
        if len(coords.neighbors) == 1 and np.linalg.norm(
                ctrl[coords.neighbors[0]] - x) <= interp.eps:
            continue  # already a control point
        ctrl[n_ctrl] = x
        dsp[n_ctrl] = d
        n_ctrl += 1
        tri.add_points(x[None])
        interp = NaturalNeighborInterpolator(ctrl[:n_ctrl], tri=tri, check=False)
    tri.close()
    field = Deformation2D(ctrl[:n_ctrl].copy(), dsp[:n_ctrl].copy(), len(source))
    return out, field


def order_sensitivity(source: np.ndarray, target: np.ndarray, points: np.ndarray, *,
                      n_orders: int = 5, seed: int = 0, margin: float | None = 0.25,
                      ) -> dict[str, float]:
    """Measure how much the incremental DFFD result depends on the insertion order.

    Runs incremental DFFD with the ``index``, ``nearest`` and ``farthest`` orders
    and ``n_orders`` random permutations (seeded), and the direct variant.

    Returns
    -------
    dict
        ``max_between_orders_cm`` / ``rms_between_orders_cm``: the largest and the
        RMS distance of a point from the mean over orders; ``max_vs_direct_cm`` /
        ``rms_vs_direct_cm``: incremental (index order) against direct.
    """
    pts = np.asarray(points, dtype=float)
    rng = np.random.default_rng(seed)
    orders: list[str | np.ndarray] = ["index", "nearest", "farthest"]
    orders += [rng.permutation(len(pts)) for _ in range(n_orders)]
    results = np.stack([deform_incremental(source, target, pts, order=o, margin=margin)[0]
                        for o in orders])
    mean = results.mean(axis=0)
    dev = np.linalg.norm(results - mean, axis=-1)
    direct, _ = deform_direct(source, target, pts, margin=margin)
    vs = np.linalg.norm(results[0] - direct, axis=-1)
    return {
        "max_between_orders_cm": float(dev.max()),
        "rms_between_orders_cm": float(np.sqrt(np.mean(dev ** 2))),
        "max_vs_direct_cm": float(vs.max()),
        "rms_vs_direct_cm": float(np.sqrt(np.mean(vs ** 2))),
    }
