"""Dirichlet free-form deformation (paper section 3.2): incremental and direct."""

from __future__ import annotations

import numpy as np
import pytest

from festvis.individualize.dffd import (
    affine_fit,
    deform_direct,
    deform_incremental,
    frame_points,
    insertion_order,
    order_sensitivity,
)
from festvis.individualize.natural_neighbors import OutsideHullError

RNG = np.random.default_rng(11)
#: reference points around (and in) a 20 x 30 cm "head", and points to move inside
SRC = np.concatenate([RNG.uniform([-9, -19], [9, 10], size=(18, 2)),
                      [[-10, -20], [10, -20], [10, 11], [-10, 11]]])
POINTS = RNG.uniform([-8, -18], [8, 9], size=(150, 2))


def _smooth(p: np.ndarray) -> np.ndarray:
    """A known smooth non-linear deformation of the plane (cm)."""
    x, y = p[..., 0], p[..., 1]
    return np.stack([x * (1.06 + 0.01 * y) + 0.2 * np.sin(y / 4),
                     0.95 * y + 0.004 * y**2 + 0.1 * np.cos(x / 3)], axis=-1)


@pytest.mark.parametrize("method", ["incremental", "direct"])
def test_reference_points_land_on_their_targets(method):
    dst = _smooth(SRC)
    pts = np.concatenate([POINTS, SRC[:5]])  # some model points are reference points
    fn = deform_incremental if method == "incremental" else deform_direct
    moved, field = fn(SRC, dst, pts)
    np.testing.assert_allclose(moved[-5:], dst[:5], atol=1e-12)
    np.testing.assert_allclose(field(SRC), dst, atol=1e-12)


@pytest.mark.parametrize("order", ["index", "nearest", "farthest"])
def test_an_affine_map_is_reproduced_exactly_whatever_the_order(order):
    A = np.array([[1.08, 0.05], [-0.03, 0.93]])
    b = np.array([0.4, -0.7])
    dst = SRC @ A.T + b
    moved, field = deform_incremental(SRC, dst, POINTS, order=order)
    np.testing.assert_allclose(moved, POINTS @ A.T + b, atol=1e-10)
    direct, _ = deform_direct(SRC, dst, POINTS)
    np.testing.assert_allclose(direct, POINTS @ A.T + b, atol=1e-10)
    # the field extends the same map to other points (e.g. a viseme's)
    other = RNG.uniform([-8, -18], [8, 9], size=(40, 2))
    np.testing.assert_allclose(field(other), other @ A.T + b, atol=1e-10)


def test_incremental_points_join_the_control_set():
    dst = _smooth(SRC)
    moved, field = deform_incremental(SRC, dst, POINTS)
    # every inserted point is a control point carrying its displacement
    assert len(field.control) == len(SRC) + len(frame_points(SRC)) + len(POINTS)
    np.testing.assert_allclose(field(POINTS), moved, atol=1e-12)
    assert field.n_reference == len(SRC)


def test_coincident_points_share_a_displacement_and_are_inserted_once():
    dst = _smooth(SRC)
    pts = np.concatenate([POINTS[:20], POINTS[:20]])  # e.g. left/right points in a profile
    moved, field = deform_incremental(SRC, dst, pts)
    np.testing.assert_array_equal(moved[:20], moved[20:])
    assert len(field.control) == len(SRC) + len(frame_points(SRC)) + 20


def test_direct_dffd_follows_a_smooth_deformation():
    dst = _smooth(SRC)
    moved, _ = deform_direct(SRC, dst, POINTS)
    err = np.linalg.norm(moved - _smooth(POINTS), axis=1)
    shift = np.linalg.norm(_smooth(POINTS) - POINTS, axis=1)
    # far better than not moving at all, and within a few mm with 22 references
    assert np.sqrt(np.mean(err**2)) < 0.2 * np.sqrt(np.mean(shift**2))
    assert err.max() < 0.6


def test_the_insertion_order_matters_a_little():
    dst = _smooth(SRC)
    a, _ = deform_incremental(SRC, dst, POINTS, order="index")
    b, _ = deform_incremental(SRC, dst, POINTS, order="farthest")
    diff = np.linalg.norm(a - b, axis=1)
    assert diff.max() > 1e-6  # the order changes the result ...
    stats = order_sensitivity(SRC, dst, POINTS[:60], n_orders=1)
    shift = np.sqrt(np.mean(np.sum((dst - SRC) ** 2, axis=1)))
    # ... by much less than the deformation itself
    assert 0 < stats["rms_between_orders_cm"] < 0.05 * shift
    assert stats["max_vs_direct_cm"] > 0


def test_the_frame_makes_outside_points_work():
    dst = _smooth(SRC)
    outside = np.array([[14.0, 0.0], [0.0, 15.0]])
    with pytest.raises(OutsideHullError):
        deform_direct(SRC, dst, outside, margin=None)
    moved, field = deform_direct(SRC, dst, outside)
    A, b = affine_fit(SRC, dst)
    # out there the deformation tends to the affine fit of the references
    assert np.all(np.linalg.norm(moved - (outside @ A.T + b), axis=1) < 0.5)
    frame = frame_points(np.concatenate([SRC, outside]))
    np.testing.assert_allclose(field(frame), frame @ A.T + b, atol=1e-9)


def test_insertion_orders_and_bad_input():
    assert list(insertion_order(SRC, POINTS[:4], "index")) == [0, 1, 2, 3]
    near = insertion_order(SRC, POINTS, "nearest")
    far = insertion_order(SRC, POINTS, "farthest")
    assert sorted(near) == list(range(len(POINTS))) and list(far) == list(near[::-1])
    with pytest.raises(ValueError, match="permutation"):
        insertion_order(SRC, POINTS[:3], [0, 0, 1])
    with pytest.raises(ValueError, match="unknown insertion order"):
        insertion_order(SRC, POINTS, "random")
    with pytest.raises(ValueError, match="three"):
        deform_direct(SRC[:2], SRC[:2], POINTS)
    with pytest.raises(ValueError, match="both be"):
        deform_direct(SRC, SRC[:-1], POINTS)
