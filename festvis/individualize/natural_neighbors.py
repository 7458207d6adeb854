"""Sibson natural-neighbour coordinates in the plane.

The natural coordinates of a query point ``x`` with respect to a point set ``P``
(Sibson 1980; the paper's section 3.2 and figure 6) are found by inserting ``x``
into the Voronoi diagram of ``P``: the new Voronoi cell of ``x`` takes ("steals")
part of the cells of some points of ``P``, its *natural neighbours*, and the
natural coordinate of neighbour ``i`` is

    w_i(x) = area(V_new(x) ∩ V_old(p_i)) / area(V_new(x)).

They are non-negative, sum to one, reproduce linear functions exactly
(``sum_i w_i p_i = x``), are local (non-zero only for natural neighbours), and
at a data point ``p_j`` they are the unit vector ``e_j``, so an interpolant
``f(x) = sum_i w_i f_i`` reproduces the data exactly.

How they are computed
---------------------
The natural neighbours of ``x`` are the vertices of the Delaunay triangles whose
circumcircle contains ``x`` (the Bowyer-Watson *cavity*). The area stolen from
neighbour ``a`` is the polygon bounded by the old Voronoi vertices (circumcentres)
of the cavity triangles around ``a`` and by the new Voronoi vertices
``circ(x, a, b)`` on the cavity's boundary edges. Its area is accumulated with
the shoelace formula edge by edge, for many queries at once in NumPy, and every
point it uses is finite for a query strictly inside the convex hull (a query on
an interior Delaunay edge, which makes Watson's triangle-fan formula divide by
zero, is no special case here).

Outside the convex hull
-----------------------
A query on or outside the convex hull of ``P`` has an unbounded Voronoi cell, so
its Sibson coordinates are not defined. Such queries raise
:class:`OutsideHullError` (queries that coincide with a data point are always
fine). The paper avoids the case by adding reference points on the edge of the
projections so that every model point lies inside; :mod:`festvis.individualize.dffd`
does the same with a frame of edge points (see there). Close to the hull the cell
becomes a needle whose length grows as the inverse of the query's distance from the
hull, and the coordinates, computed in floating point, lose digits accordingly: within
about 1e-6 of the points' span from the hull they may be wrong in the first digit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.spatial import Delaunay, QhullError, cKDTree

__all__ = [
    "NaturalCoordinates",
    "NaturalNeighborInterpolator",
    "OutsideHullError",
    "natural_coordinates",
]

#: Queries per block in the vectorized cavity test (memory: block x triangles booleans).
_BLOCK = 2048


class OutsideHullError(ValueError):
    """A query point lies on or outside the convex hull of the data points."""


@dataclass(frozen=True)
class NaturalCoordinates:
    """The natural neighbours of one query point and its Sibson coordinates.

    Attributes
    ----------
    neighbors
        (k,) indices into the data points, ascending.
    weights
        (k,) Sibson coordinates, each > 0, summing to one.
    """

    neighbors: np.ndarray
    weights: np.ndarray


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _circumcenters(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Circumcentres of the triangles (a, b, c), each (..., 2); computed relative to ``a``."""
    ba = b - a
    ca = c - a
    d = 2.0 * _cross(ba, ca)
    bb = np.einsum("...i,...i->...", ba, ba)
    cc = np.einsum("...i,...i->...", ca, ca)
    ux = (ca[..., 1] * bb - ba[..., 1] * cc) / d
    uy = (ba[..., 0] * cc - ca[..., 0] * bb) / d
    return a + np.stack([ux, uy], axis=-1)


class NaturalNeighborInterpolator:
    """Sibson natural-neighbour coordinates and interpolation over a fixed point set.

    Parameters
    ----------
    points
        (N, 2) data points, at least three, not all collinear, no two equal
        (within ``tol`` of the set's size).
    tol
        Relative tolerance (times the bounding-box diagonal) for "coincides with a
        data point" and "on the convex hull".
    tri
        A Delaunay triangulation of ``points`` already made (e.g. updated point by
        point with ``add_points``, as incremental DFFD does); made here if None.
    check
        Check that no two points coincide (skip only when the caller guarantees it).

    Examples
    --------
    >>> interp = NaturalNeighborInterpolator(np.array([[0, 0], [1, 0], [0, 1], [1, 1.]]))
    >>> interp(np.array([0., 1, 1, 2]), np.array([[0.25, 0.5]]))  # f = x + y, linear
    array([0.75])
    """

    def __init__(self, points: np.ndarray, *, tol: float = 1e-9, tri: Delaunay | None = None,
                 check: bool = True) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must be (N, 2), got shape {pts.shape}")
        if len(pts) < 3:
            raise ValueError("natural-neighbour coordinates need at least three points")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points must be finite")
        self.points = pts
        self.scale = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        self.eps = tol * self.scale
        self._tree = cKDTree(pts)
        if check:
            close = self._tree.query_pairs(max(self.eps, 0.0))
            if close:
                i, j = sorted(close)[0]
                raise ValueError(f"points {i} and {j} coincide; natural neighbours need "
                                 "distinct points")
        if tri is None:
            try:
                tri = Delaunay(pts)
            except QhullError as exc:
                raise ValueError("points are all collinear; no Voronoi cell is bounded") from exc
        elif len(tri.points) != len(pts):
            raise ValueError("the triangulation is not of these points")
        self.tri = tri
        simplices = tri.simplices.copy()
        # Orient every triangle counter-clockwise.
        a, b, c = (pts[simplices[:, k]] for k in range(3))
        cw = _cross(b - a, c - a) < 0
        simplices[cw] = simplices[cw][:, [0, 2, 1]]
        neighbors = tri.neighbors.copy()
        neighbors[cw] = neighbors[cw][:, [0, 2, 1]]
        self.simplices = simplices
        # neighbors[t, k] is opposite vertex k; store the triangle across edge (v_k -> v_k+1).
        self._across = neighbors[:, [2, 0, 1]]
        a, b, c = (pts[simplices[:, k]] for k in range(3))
        self._centers = _circumcenters(a, b, c)
        self._radius2 = np.einsum("ij,ij->i", a - self._centers, a - self._centers)
        # Hull as half-planes n.x <= h (n unit outward normal).
        edges = tri.convex_hull
        p0, p1 = pts[edges[:, 0]], pts[edges[:, 1]]
        d = p1 - p0
        n = np.stack([d[:, 1], -d[:, 0]], axis=1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        h = np.einsum("ij,ij->i", n, p0)
        centroid = pts.mean(axis=0)
        flip = n @ centroid > h
        n[flip] *= -1
        h[flip] *= -1
        self._hull_n, self._hull_h = n, h

    # ------------------------------------------------------------------ queries
    def inside(self, queries: np.ndarray) -> np.ndarray:
        """(M,) bool: strictly inside the convex hull (by more than the tolerance)."""
        q = np.atleast_2d(np.asarray(queries, dtype=float))
        return np.all(q @ self._hull_n.T - self._hull_h < -self.eps, axis=1)

    def weights(self, queries: np.ndarray) -> sparse.csr_array:
        """Sibson coordinates of each query with respect to every data point.

        Parameters
        ----------
        queries
            (M, 2) query points, each strictly inside the convex hull or equal to
            a data point.

        Returns
        -------
        scipy.sparse.csr_array
            (M, N); row ``m`` holds the natural coordinates of query ``m``: non-zero
            only at its natural neighbours, summing to one.

        Raises
        ------
        OutsideHullError
            If a query is on or outside the convex hull and is not a data point.
        """
        q = np.atleast_2d(np.asarray(queries, dtype=float))
        if q.ndim != 2 or q.shape[1] != 2:
            raise ValueError(f"queries must be (M, 2), got shape {q.shape}")
        m, n = len(q), len(self.points)
        dist, nearest = self._tree.query(q)
        hit = dist <= self.eps
        rows = [np.flatnonzero(hit)]
        cols = [nearest[hit]]
        vals = [np.ones(int(hit.sum()))]
        rest = np.flatnonzero(~hit)
        if rest.size:
            self._check_inside(q, rest)
            for start in range(0, rest.size, _BLOCK):
                idx = rest[start:start + _BLOCK]
                r, c, v = self._stolen_areas(q[idx])
                rows.append(idx[r])
                cols.append(c)
                vals.append(v)
        w = sparse.coo_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(m, n)).tocsr()
        w.sum_duplicates()
        total = np.asarray(w.sum(axis=1)).ravel()
        w = sparse.diags_array(1.0 / total) @ w
        w.data[np.abs(w.data) < 1e-15] = 0.0
        w.eliminate_zeros()
        return w.tocsr()

    def _check_inside(self, q: np.ndarray, rows: np.ndarray) -> None:
        outside = ~self.inside(q[rows])
        if outside.any():
            k = rows[np.flatnonzero(outside)[0]]
            raise OutsideHullError(
                f"query {k} at ({q[k, 0]:.6g}, {q[k, 1]:.6g}) is on or outside the convex "
                f"hull of the {len(self.points)} points; its Voronoi cell is unbounded")

    def coordinates(self, query: np.ndarray) -> NaturalCoordinates:
        """The natural neighbours and Sibson coordinates of one query point (2,).

        The same numbers as a row of :meth:`weights`, without building a sparse matrix
        (incremental DFFD asks for one point at a time).
        """
        q = np.asarray(query, dtype=float).reshape(1, 2)
        dist, nearest = self._tree.query(q[0])
        if dist <= self.eps:
            return NaturalCoordinates(np.array([int(nearest)]), np.array([1.0]))
        self._check_inside(q, np.array([0]))
        _, cols, vals = self._stolen_areas(q)
        sums = np.bincount(cols, weights=vals, minlength=len(self.points))
        w = sums / sums.sum()
        nz = np.flatnonzero(np.abs(w) >= 1e-15)
        return NaturalCoordinates(nz, w[nz])

    def __call__(self, values: np.ndarray, queries: np.ndarray) -> np.ndarray:
        """Interpolate ``values`` (N, ...) at ``queries`` (M, 2): sum_i w_i values_i."""
        vals = np.asarray(values, dtype=float)
        if len(vals) != len(self.points):
            raise ValueError(f"values has {len(vals)} rows for {len(self.points)} points")
        w = self.weights(queries)
        flat = vals.reshape(len(vals), -1)
        return (w @ flat).reshape((w.shape[0], *vals.shape[1:]))

    # ------------------------------------------------------------ the geometry
    def _locate(self, q: np.ndarray, test: np.ndarray) -> np.ndarray:
        """Index of a triangle holding each query, among those whose circle holds it.

        (Cheaper than ``Delaunay.find_simplex`` on a new triangulation, which first
        computes a transform for every triangle.)
        """
        qi, ti = np.nonzero(test)
        pts, simp = self.points, self.simplices
        x = q[qi]
        tol = -1e-12 * self.scale ** 2
        inside = np.ones(len(qi), dtype=bool)
        for k in range(3):
            a = pts[simp[ti, k]]
            b = pts[simp[ti, (k + 1) % 3]]
            inside &= _cross(b - a, x - a) >= tol
        start = np.full(len(q), -1)
        start[qi[inside][::-1]] = ti[inside][::-1]  # the first hit of each query
        missing = start < 0
        if missing.any():
            start[missing] = self.tri.find_simplex(q[missing])
        return start

    def _cavity(self, q: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Bowyer-Watson cavity of each query: the triangles its point would destroy.

        ``test[m, t]`` says whether query ``m`` lies strictly inside triangle ``t``'s
        circumcircle. The cavity is the connected set of such triangles around the one
        holding the query (a flood fill over triangle neighbours, so that a far triangle
        whose circle passes through the point by round-off cannot join it); the holding
        triangle always belongs, even if it failed the strict test by round-off.

        Returns
        -------
        qi, ti : ndarray
            (query row, triangle) pairs, sorted by ``qi * len(simplices) + ti``.
        """
        start = self._locate(q, test)
        ntri = len(self.simplices)
        cq, ct = np.nonzero(test)
        cand = cq * ntri + ct  # candidate (query, triangle) pairs, sorted
        seed = np.arange(len(q)) * ntri + start
        member = np.zeros(len(cand), dtype=bool)
        pos = np.searchsorted(cand, seed)
        found = (pos < len(cand)) & (cand[np.minimum(pos, len(cand) - 1)] == seed)
        member[pos[found]] = True
        frontier = pos[found]
        while frontier.size:
            fq, ft = cq[frontier], ct[frontier]
            nb = self._across[ft].ravel()
            nq = np.repeat(fq, 3)
            ok = nb >= 0
            want = nq[ok] * ntri + nb[ok]
            p = np.searchsorted(cand, want)
            hit = (p < len(cand)) & (cand[np.minimum(p, len(cand) - 1)] == want)
            p = np.unique(p[hit])
            frontier = p[~member[p]]
            member[frontier] = True
        qi, ti = cq[member], ct[member]
        if not found.all():  # the holding triangle failed the strict test (round-off)
            miss = np.flatnonzero(~found)
            qi = np.concatenate([qi, miss])
            ti = np.concatenate([ti, start[miss]])
            order = np.argsort(qi * ntri + ti, kind="stable")
            qi, ti = qi[order], ti[order]
        return qi, ti

    def _stolen_areas(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stolen (twice-signed-area) contributions for queries strictly inside the hull.

        Returns (query row, data point, area contribution) triples; summed per
        (row, point) they are twice the area of V_new(x) ∩ V_old(point).
        """
        pts, simp, centers = self.points, self.simplices, self._centers
        d = q[:, None, :] - centers[None, :, :]
        test = np.einsum("mtk,mtk->mt", d, d) < self._radius2[None, :] * (1 - 1e-12)
        qi, ti = self._cavity(q, test)
        ntri = len(simp)
        key = qi * ntri + ti  # sorted
        rows, cols, vals = [], [], []
        x = q[qi]
        o = centers[ti]
        # Boundary edges: G = circ(x, u, w) for each directed edge u->w whose
        # across-triangle is not in this query's cavity.
        bnd_u, bnd_w, bnd_q, bnd_g = [], [], [], []
        for k in range(3):
            u = simp[ti, k]
            w = simp[ti, (k + 1) % 3]
            across = self._across[ti, k]
            akey = qi * ntri + across
            pos = np.searchsorted(key, akey)
            pos = np.minimum(pos, len(key) - 1)
            interior = (across >= 0) & (key[pos] == akey)
            # Interior edge u->w of t: the Voronoi edge o_t -> o_t' lies on w's cell,
            # traversed counter-clockwise around w (t is before t' around w).
            ii = np.flatnonzero(interior)
            rows.append(qi[ii])
            cols.append(w[ii])
            vals.append(_cross(o[ii], centers[across[ii]]))
            bb = np.flatnonzero(~interior)
            g = _circumcenters(x[bb], pts[u[bb]], pts[w[bb]])
            # entering u's polygon: G -> o_t ; leaving w's polygon: o_t -> G
            rows += [qi[bb], qi[bb]]
            cols += [u[bb], w[bb]]
            vals += [_cross(g, o[bb]), _cross(o[bb], g)]
            bnd_u.append(u[bb])
            bnd_w.append(w[bb])
            bnd_q.append(qi[bb])
            bnd_g.append(g)
        bu, bw, bq = np.concatenate(bnd_u), np.concatenate(bnd_w), np.concatenate(bnd_q)
        bg = np.concatenate(bnd_g)
        # Closing edge on the bisector of (x, v): G_in(v) -> G_out(v), where the
        # cavity boundary (counter-clockwise) enters v by edge (.->v) and leaves by (v->.).
        npts = len(pts)
        out_key = bq * npts + bu
        order = np.argsort(out_key, kind="stable")
        in_key = bq * npts + bw
        pos = np.searchsorted(out_key[order], in_key)
        g_out = bg[order[np.minimum(pos, len(order) - 1)]]
        rows.append(bq)
        cols.append(bw)
        vals.append(_cross(bg, g_out))
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def natural_coordinates(points: np.ndarray, query: np.ndarray) -> NaturalCoordinates:
    """Natural neighbours and Sibson coordinates of ``query`` (2,) in ``points`` (N, 2).

    A convenience for one query; build a :class:`NaturalNeighborInterpolator` to
    query one point set many times.
    """
    return NaturalNeighborInterpolator(points).coordinates(query)
