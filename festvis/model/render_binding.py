"""How the render mesh follows the model points.

Each render vertex is a fixed combination of a few model points plus a fixed offset,

    v_j = sum_k w_jk p_{i_jk} + d_j        (weights of a vertex sum to 1),

so the render mesh is linear in the points, and through ``p = p_mean + M alpha`` linear in the
articulatory parameters: one matrix product per frame. Because the weights sum to one, moving
all the points by the same vector moves the mesh with them; an individualized model (whose
points are deformed) carries its render mesh along through the same binding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class RenderBinding:
    """Sparse linear map from model points (P, 3) to render vertices (V, 3).

    Attributes
    ----------
    indices : ndarray (V, K) int32
        The model points each vertex follows (unused slots repeat a valid index with weight 0).
    weights : ndarray (V, K) float64
        Their weights; each row sums to 1.
    offsets : ndarray (V, 3) float64
        Fixed offsets ``d_j`` in cm.
    """

    indices: np.ndarray
    weights: np.ndarray
    offsets: np.ndarray

    @property
    def n_vertices(self) -> int:
        """Number of render vertices V."""
        return int(self.indices.shape[0])

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Render vertices (..., V, 3) in cm for model points (..., P, 3) in cm."""
        pts = np.asarray(points, dtype=np.float64)
        gathered = pts[..., self.indices, :]  # (..., V, K, 3)
        return np.einsum("...vkc,vk->...vc", gathered, self.weights) + self.offsets

    def apply_linear(self, vectors: np.ndarray) -> np.ndarray:
        """Apply the linear part only (no offsets): for displacement fields such as ``M``."""
        vec = np.asarray(vectors, dtype=np.float64)
        return np.einsum("...vkc,vk->...vc", vec[..., self.indices, :], self.weights)


def identity_binding(n_points: int) -> RenderBinding:
    """The binding of a render mesh whose vertices are the model points themselves."""
    return RenderBinding(
        indices=np.arange(n_points, dtype=np.int32)[:, None],
        weights=np.ones((n_points, 1)),
        offsets=np.zeros((n_points, 3)),
    )


def idw_binding(
    vertices: np.ndarray,
    points: np.ndarray,
    candidates: list[np.ndarray],
    *,
    k: int = 4,
    power: float = 2.0,
) -> RenderBinding:
    """Bind vertices to their nearest allowed points by inverse-distance weights.

    Parameters
    ----------
    vertices : ndarray (V, 3)
        Render vertices in the rest shape, cm.
    points : ndarray (P, 3)
        Model points in the same rest shape, cm.
    candidates : list of V index arrays
        For each vertex, the points it may follow (e.g. only upper-lip points for a vertex
        of the upper lip, so the lips can part).
    k : int
        Number of nearest allowed points each vertex follows.
    power : float
        Inverse-distance exponent.

    Returns
    -------
    RenderBinding
        Offsets are chosen so that the rest shape is reproduced exactly.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    nv = vertices.shape[0]
    idx = np.zeros((nv, k), dtype=np.int32)
    w = np.zeros((nv, k))
    for j in range(nv):
        cand = np.asarray(candidates[j], dtype=np.int64)
        d = np.linalg.norm(points[cand] - vertices[j], axis=1)
        order = np.argsort(d, kind="stable")[:k]
        sel = cand[order]
        dist = d[order]
        if dist[0] < 1e-9:
            ww = np.zeros(len(sel))
            ww[0] = 1.0
        else:
            ww = 1.0 / dist**power
            ww /= ww.sum()
        m = len(sel)
        idx[j, :m] = sel
        idx[j, m:] = sel[0]
        w[j, :m] = ww
    offsets = vertices - np.einsum("vkc,vk->vc", points[idx], w)
    return RenderBinding(indices=idx, weights=w, offsets=offsets)


def affine_binding(vertices: np.ndarray, points: np.ndarray, frame: np.ndarray) -> RenderBinding:
    """Bind vertices rigidly-affinely to a frame of four non-coplanar points.

    Each vertex gets the affine (barycentric) coordinates of its rest position with respect to
    the four ``frame`` points, so whatever affine motion (in particular a rigid rotation of the
    jaw) those points undergo, the vertices undergo too. Offsets are zero.
    """
    frame = np.asarray(frame, dtype=np.int64)
    pts = np.asarray(points, dtype=np.float64)[frame]  # (4, 3)
    a = np.vstack([pts.T, np.ones(4)])  # (4, 4)
    rhs = np.vstack([np.asarray(vertices, dtype=np.float64).T, np.ones(len(vertices))])
    w = np.linalg.solve(a, rhs).T  # (V, 4)
    idx = np.tile(frame.astype(np.int32), (len(vertices), 1))
    offsets = np.asarray(vertices) - np.einsum("vkc,vk->vc", np.asarray(points)[idx], w)
    return RenderBinding(indices=idx, weights=w, offsets=offsets)


def concat_bindings(parts: list[RenderBinding]) -> RenderBinding:
    """Stack bindings of consecutive vertex blocks into one (padding K with zero weights)."""
    k = max(b.indices.shape[1] for b in parts)
    idx, w, off = [], [], []
    for b in parts:
        pad = k - b.indices.shape[1]
        idx.append(np.hstack([b.indices, np.repeat(b.indices[:, :1], pad, axis=1)]))
        w.append(np.hstack([b.weights, np.zeros((b.weights.shape[0], pad))]))
        off.append(b.offsets)
    return RenderBinding(indices=np.vstack(idx).astype(np.int32), weights=np.vstack(w),
                         offsets=np.vstack(off))


def fitted_binding(
    vertices: np.ndarray,
    points: np.ndarray,
    point_motion: np.ndarray,
    vertex_motion: np.ndarray,
    candidates: list[np.ndarray],
    *,
    reg: float = 1e-3,
    sigma: float = 0.8,
) -> RenderBinding:
    """Bind vertices so that they follow example motions as closely as possible.

    For each vertex, weights over its candidate points (summing to 1) are fitted by least
    squares so that the weighted candidate motion reproduces the vertex's own motion over the
    examples, regularized towards smooth Gaussian-kernel weights; the offsets then reproduce the
    rest shape exactly.

    Parameters
    ----------
    vertices : (V, 3) rest vertices, cm.
    points : (P, 3) rest points, cm.
    point_motion : (N, P, 3) point positions in N example shapes, cm.
    vertex_motion : (N, V, 3) vertex positions in the same shapes, cm.
    candidates : V arrays of the same length K: the points each vertex may follow.
    reg : relative weight of the pull towards smooth kernel weights.
    sigma : width (cm) of the Gaussian kernel of those smooth weights.
    """
    cand = np.asarray(np.stack(candidates), dtype=np.int64)  # (V, K)
    nv, k = cand.shape
    d = np.linalg.norm(points[cand] - vertices[:, None, :], axis=2)
    w0 = np.exp(-0.5 * ((d - d[:, :1]) / sigma) ** 2)
    w0 /= w0.sum(axis=1, keepdims=True)
    dp = point_motion - point_motion.mean(axis=0)  # (N, P, 3)
    dv = vertex_motion - vertex_motion.mean(axis=0)  # (N, V, 3)
    a = dp[:, cand, :]  # (N, V, K, 3)
    a = np.moveaxis(a, 1, 0)  # (V, N, K, 3)
    a = np.moveaxis(a, 3, 2).reshape(nv, -1, k)  # (V, N*3, K)
    b = np.moveaxis(dv, 1, 0).reshape(nv, -1)  # (V, N*3)
    ata = np.einsum("vnk,vnl->vkl", a, a)
    atb = np.einsum("vnk,vn->vk", a, b)
    lam = reg * np.trace(ata, axis1=1, axis2=2) / k + 1e-9
    kkt = np.zeros((nv, k + 1, k + 1))
    kkt[:, :k, :k] = 2 * (ata + lam[:, None, None] * np.eye(k))
    kkt[:, :k, k] = 1.0
    kkt[:, k, :k] = 1.0
    rhs = np.zeros((nv, k + 1))
    rhs[:, :k] = 2 * (atb + lam[:, None] * w0)
    rhs[:, k] = 1.0
    sol = np.linalg.solve(kkt, rhs[..., None])[..., 0]
    w = sol[:, :k]
    offsets = vertices - np.einsum("vkc,vk->vc", points[cand], w)
    return RenderBinding(indices=cand.astype(np.int32), weights=w, offsets=offsets)
