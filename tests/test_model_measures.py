"""The geometric measures (mm) from any frame's points."""

from __future__ import annotations

import numpy as np
import pytest

from festvis.errors import ModelError
from festvis.model import MEASURES, load_model, measure, measure_alpha
from festvis.model.build import build_model
from festvis.model.corpus import Corpus


@pytest.fixture(scope="module")
def model():
    return load_model()


def _set(model, pts, **where):
    pts = pts.copy()
    for name, xyz in where.items():
        pts[model.landmark(name)] = xyz
    return pts


def test_measures_on_known_geometry(model):
    pts = model.mean.copy()
    pts[model.groups["lower_lip"]] = (0.0, -9.0, 1.0)  # the lower lip, but for its midpoints
    pts = _set(model, pts,
               nose_root=(0, 0, 0), lip_upper_inner_mid=(0, -7.0, 1.0),
               lip_lower_inner_mid=(0, -7.8, 1.0), lip_corner_left=(2.4, -7.4, 0.2),
               lip_corner_right=(-2.4, -7.4, 0.2), lip_upper_outer_mid=(0, -6.6, 1.3),
               lip_lower_outer_mid=(0, -8.2, 1.1), upper_incisor=(0, -7.4, 0.3),
               lower_incisor=(0, -8.6, 0.3))
    m = measure(model, pts)
    assert set(m) == set(MEASURES)
    assert m["lip_aperture_mm"] == pytest.approx(8.0)
    assert m["lip_width_mm"] == pytest.approx(48.0)
    assert m["lip_protrusion_mm"] == pytest.approx(12.0)
    assert m["jaw_opening_mm"] == pytest.approx(12.0)
    # nearest lower-lip point to the incisor edge: the inner midpoint, 4 mm down, 7 mm forward
    assert m["lowerlip_teeth_mm"] == pytest.approx(np.hypot(4.0, 7.0))


def test_overlapping_lips_count_as_closed(model):
    pts = _set(model, model.mean, lip_upper_inner_mid=(0, -7.3, 1.0),
               lip_lower_inner_mid=(0, -7.1, 1.0))
    assert measure(model, pts)["lip_aperture_mm"] == 0.0


def test_measures_are_relative_to_the_nose_root(model):
    pts = model.points(model.alpha_of("u:"))
    a, b = measure(model, pts), measure(model, pts + np.array([1.0, -2.0, 3.0]))
    for k in MEASURES:
        assert a[k] == pytest.approx(b[k]), k


def test_measures_broadcast_over_frames(model):
    alpha = np.stack([model.alpha_of("a:"), model.alpha_of("i:"), model.alpha_of("apa")])
    m = measure_alpha(model, alpha)
    assert all(v.shape == (3,) for v in m.values())
    single = measure_alpha(model, alpha[1])
    assert single["lip_width_mm"] == pytest.approx(m["lip_width_mm"][1])
    grid = measure_alpha(model, np.zeros((2, 4, 6)))
    assert grid["jaw_opening_mm"].shape == (2, 4)


def test_a_model_without_landmarks_cannot_be_measured():
    rng = np.random.default_rng(0)
    data = rng.normal(size=(8, 10, 3))
    c = Corpus(labels=tuple(f"v{i}" for i in range(8)),
               point_names=tuple(f"p{i}" for i in range(10)), data=data,
               groups={"jaw": np.arange(3), "lips": np.arange(3, 7), "larynx": np.arange(7, 10)})
    m, _ = build_model(c)
    with pytest.raises(ModelError, match="no landmark 'nose_root'"):
        measure_alpha(m, np.zeros(6))
