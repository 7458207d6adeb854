"""Sibson natural-neighbour coordinates: the properties the paper's DFFD relies on."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, Delaunay

from festvis.individualize.natural_neighbors import (
    NaturalNeighborInterpolator,
    OutsideHullError,
    natural_coordinates,
)


def _clip(poly: list[tuple[Fraction, Fraction]], n: tuple[Fraction, Fraction],
          c: Fraction) -> list[tuple[Fraction, Fraction]]:
    """Keep the part of convex polygon ``poly`` with n.y <= c (Sutherland-Hodgman)."""
    out = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        fp = n[0] * p[0] + n[1] * p[1] - c
        fq = n[0] * q[0] + n[1] * q[1] - c
        if fp <= 0:
            out.append(p)
        if fp * fq < 0:
            t = fp / (fp - fq)
            out.append((p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t))
    return out


def _area(poly: list[tuple[Fraction, Fraction]]) -> Fraction:
    if len(poly) < 3:
        return Fraction(0)
    return abs(sum(p[0] * q[1] - p[1] * q[0]
                   for p, q in zip(poly, poly[1:] + poly[:1], strict=True))) / 2


def _circumcentre(t: np.ndarray) -> np.ndarray:
    (ax, ay), (bx, by), (cx, cy) = t
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    return np.array([a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by),
                     a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)]) / d


def _sibson_by_clipping(points: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Independent oracle: clip Voronoi cells as polygons, straight from the definition.

    V_new(x) = {y: |y-x| <= |y-p_j| for all j}; the area stolen from i is
    V_new(x) ∩ {y: |y-p_i| <= |y-p_j| for all j}. Computed in exact rational arithmetic
    (the float coordinates are exact fractions), so the oracle has no rounding of its
    own: near-collinear point sets make the cells long slivers, where a float oracle
    loses more digits than the interpolator it checks.
    """
    pts = [(Fraction(float(u)), Fraction(float(v))) for u, v in points]
    q = (Fraction(float(x[0])), Fraction(float(x[1])))
    # a box that surely holds x's cell: the cell's corners are the circumcentres of the
    # Delaunay triangles at x, so ten times their farthest distance from x is enough
    tri = Delaunay(np.vstack([points, x]))
    corners = tri.points[tri.simplices[np.any(tri.simplices == len(points), axis=1)]]
    reach = max(float(np.linalg.norm(_circumcentre(c) - x)) for c in corners)
    r = Fraction(10 * (reach + float(np.ptp(points, axis=0).max())))
    lo, hi = (q[0] - r, q[1] - r), (q[0] + r, q[1] + r)
    cell = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]

    def bisector(a, b):  # {y: |y-a| <= |y-b|}  <=>  (b - a).y <= (|b|^2 - |a|^2) / 2
        return (b[0] - a[0], b[1] - a[1]), (b[0] ** 2 + b[1] ** 2 - a[0] ** 2 - a[1] ** 2) / 2

    for p in pts:
        cell = _clip(cell, *bisector(q, p))
    assert all(abs(v[k] - q[k]) < r for v in cell for k in (0, 1)), "box too small"
    total = _area(cell)
    areas = np.zeros(len(pts))
    for i, pi in enumerate(pts):
        part = cell
        for j, pj in enumerate(pts):
            if j != i and part:
                part = _clip(part, *bisector(pi, pj))
        areas[i] = float(_area(part) / total)
    return areas


def _dense(interp: NaturalNeighborInterpolator, queries: np.ndarray) -> np.ndarray:
    return interp.weights(queries).toarray()


RNG = np.random.default_rng(7)
POINTS = RNG.random((25, 2)) * 10.0


def _inside_queries(interp, n, rng):
    q = rng.random((n * 3, 2)) * 10.0
    return q[interp.inside(q)][:n]


def test_matches_the_definition_by_polygon_clipping():
    interp = NaturalNeighborInterpolator(POINTS)
    queries = _inside_queries(interp, 40, np.random.default_rng(1))
    w = _dense(interp, queries)
    for x, row in zip(queries, w, strict=True):
        np.testing.assert_allclose(row, _sibson_by_clipping(POINTS, x), atol=1e-9)
        one = interp.coordinates(x)  # the single-query path gives the same numbers
        np.testing.assert_array_equal(one.neighbors, np.flatnonzero(row))
        np.testing.assert_allclose(one.weights, row[one.neighbors], atol=1e-14)


def test_sum_to_one_and_reproduce_linear_functions():
    interp = NaturalNeighborInterpolator(POINTS)
    queries = _inside_queries(interp, 500, np.random.default_rng(2))
    w = interp.weights(queries)
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    assert w.data.min() > 0
    # linear precision: sum w_i p_i = x, and any affine function is reproduced
    np.testing.assert_allclose(w @ POINTS, queries, atol=1e-10)
    f = 3.0 * POINTS[:, 0] - 2.0 * POINTS[:, 1] + 5.0
    np.testing.assert_allclose(interp(f, queries), 3.0 * queries[:, 0] - 2.0 * queries[:, 1] + 5,
                               atol=1e-9)


def test_nonzero_exactly_at_the_natural_neighbours():
    """The natural neighbours are the Delaunay neighbours of x in the triangulation of P ∪ {x}."""
    interp = NaturalNeighborInterpolator(POINTS)
    for x in _inside_queries(interp, 60, np.random.default_rng(3)):
        coords = interp.coordinates(x)
        tri = Delaunay(np.vstack([POINTS, x]))
        indptr, indices = tri.vertex_neighbor_vertices
        expected = np.sort(indices[indptr[len(POINTS)]:indptr[len(POINTS) + 1]])
        np.testing.assert_array_equal(coords.neighbors, expected)


def test_a_far_point_does_not_change_the_coordinates():
    """Locality: moving a point that is no natural neighbour of x leaves w(x) unchanged."""
    interp = NaturalNeighborInterpolator(POINTS)
    x = _inside_queries(interp, 1, np.random.default_rng(4))[0]
    coords = interp.coordinates(x)
    others = np.setdiff1d(np.arange(len(POINTS)), coords.neighbors)
    far = others[np.argmax(np.linalg.norm(POINTS[others] - x, axis=1))]
    moved = POINTS.copy()
    moved[far] += (moved[far] - x) * 0.2  # further away still
    again = natural_coordinates(moved, x)
    np.testing.assert_array_equal(again.neighbors, coords.neighbors)
    np.testing.assert_allclose(again.weights, coords.weights, atol=1e-12)


def test_reproduce_the_data_at_the_data_points():
    interp = NaturalNeighborInterpolator(POINTS)
    w = _dense(interp, POINTS)
    np.testing.assert_array_equal(w, np.eye(len(POINTS)))
    disp = np.random.default_rng(5).normal(size=(len(POINTS), 2))
    np.testing.assert_allclose(interp(disp, POINTS), disp)


def test_continuous_near_a_data_point():
    interp = NaturalNeighborInterpolator(POINTS)
    inner = np.flatnonzero(interp.inside(POINTS))[0]
    near = POINTS[inner] + np.array([1e-6, -2e-6])
    w = _dense(interp, near[None])[0]
    assert w[inner] > 0.999


def test_query_on_an_interior_delaunay_edge():
    """Where Watson's triangle-fan formula divides by zero; here it is no special case."""
    interp = NaturalNeighborInterpolator(POINTS)
    tri = interp.tri
    for t in range(len(tri.simplices)):
        for k in range(3):
            if tri.neighbors[t, k] >= 0:
                a, b = np.delete(tri.simplices[t], k)
                break
        else:
            continue
        break
    x = 0.5 * (POINTS[a] + POINTS[b])
    np.testing.assert_allclose(_dense(interp, x[None])[0], _sibson_by_clipping(POINTS, x),
                               atol=1e-9)


def test_regular_grid_with_cocircular_points():
    g = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0)), axis=-1).reshape(-1, 2)
    interp = NaturalNeighborInterpolator(g)
    queries = np.array([[1.5, 1.5], [2.0, 2.5], [1.25, 3.0], [2.5, 1.0], [3.3, 2.7]])
    w = _dense(interp, queries)
    for x, row in zip(queries, w, strict=True):
        np.testing.assert_allclose(row, _sibson_by_clipping(g, x), atol=1e-9)
    # the centre of a grid square: its four corners, a quarter each
    np.testing.assert_allclose(np.sort(w[0][w[0] > 0]), [0.25] * 4, atol=1e-12)


def test_outside_or_on_the_hull_is_refused():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.4, 0.6]])
    interp = NaturalNeighborInterpolator(square)
    with pytest.raises(OutsideHullError, match="outside the convex hull"):
        interp.weights(np.array([[1.5, 0.5]]))
    with pytest.raises(OutsideHullError):
        interp.weights(np.array([[0.5, 0.0]]))  # on a hull edge: the cell is unbounded
    assert interp.weights(np.array([[1.0, 1.0]])).toarray()[0, 2] == 1.0  # a hull vertex is fine


def test_bad_point_sets_are_refused():
    with pytest.raises(ValueError, match="collinear"):
        NaturalNeighborInterpolator(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))
    with pytest.raises(ValueError, match="coincide"):
        NaturalNeighborInterpolator(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="at least three"):
        NaturalNeighborInterpolator(np.array([[0.0, 0.0], [1.0, 0.0]]))


_coord = st.floats(min_value=-100.0, max_value=100.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    pts=st.lists(st.tuples(_coord, _coord), min_size=4, max_size=30, unique=True),
    bary=st.lists(st.floats(min_value=0.05, max_value=1.0), min_size=3, max_size=3),
    seed=st.integers(min_value=0, max_value=2**16),
)
def test_properties_hold_on_random_point_sets(pts, bary, seed):
    points = np.array(pts, dtype=float)
    span = np.ptp(points, axis=0)
    if span.min() < 1e-3:
        return  # (nearly) collinear sets have no bounded cells
    try:
        interp = NaturalNeighborInterpolator(points)
    except ValueError:
        return  # collinear or coincident: refused, as tested above
    # a query strictly inside: a convex combination of a random Delaunay triangle's corners
    rng = np.random.default_rng(seed)
    t = interp.tri.simplices[rng.integers(len(interp.tri.simplices))]
    b = np.array(bary) / np.sum(bary)
    x = b @ points[t]
    if not interp.inside(x[None])[0]:
        return
    # within 1e-6 of the span from the hull the cell of x is a needle ~1e6 times longer
    # than wide, and float coordinates lose their digits there (the module docstring)
    hull = ConvexHull(points)
    if -np.max(hull.equations[:, :2] @ x + hull.equations[:, 2]) < 1e-6 * span.max():
        return
    coords = interp.coordinates(x)
    assert np.all(coords.weights > -1e-12)
    assert abs(coords.weights.sum() - 1.0) < 1e-9
    scale = max(1.0, float(np.abs(points).max()))
    np.testing.assert_allclose(coords.weights @ points[coords.neighbors], x, atol=1e-7 * scale)
    np.testing.assert_allclose(_dense(interp, x[None])[0], _sibson_by_clipping(points, x),
                               atol=1e-6)
    # at the data points the coordinates are the unit vectors
    np.testing.assert_allclose(_dense(interp, points), np.eye(len(points)), atol=0)
