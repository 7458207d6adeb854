"""``festvis curves --arkit``: 52 ARKit weights per frame in 0..1, fitted, with the error."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from festvis.cli import main
from festvis.curves import compute_curves
from festvis.errors import ModelError
from festvis.export.arkit import ARKIT_NAMES, fit_arkit, shapes_for
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_names_are_arkits_52():
    assert len(ARKIT_NAMES) == len(set(ARKIT_NAMES)) == 52
    assert ARKIT_NAMES[:2] == ("eyeBlinkLeft", "eyeLookDownLeft")
    assert ARKIT_NAMES.index("jawOpen") == 17 and ARKIT_NAMES[-1] == "tongueOut"


def test_csv_and_json(tmp_path, model):
    out = tmp_path / "c.csv"
    assert main(["-q", "curves", str(DATA / "guten_tag_wie_geht_es_ihnen.pho"), "--arkit",
                 "-o", str(out)]) == 0
    with out.open() as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert header == ["frame", "time", *ARKIT_NAMES, "fit_rms_mm", "fit_max_mm"]
    w = np.array([[float(v) for v in r[2:54]] for r in body])
    assert w.shape == (55, 52) and w.min() >= 0.0 and w.max() <= 1.0
    err = np.array([float(r[54]) for r in body])
    assert np.all(err >= 0) and err.mean() < 0.5  # mm
    jaw = w[:, ARKIT_NAMES.index("jawOpen")]
    assert jaw.max() > 0.5 and jaw.min() < 0.3  # the jaw opens and closes
    assert not w[:, ARKIT_NAMES.index("eyeBlinkLeft")].any()  # the head has no eyelids
    js = tmp_path / "c.json"
    assert main(["-q", "curves", str(DATA / "guten_tag_wie_geht_es_ihnen.pho"), "--arkit",
                 "-o", str(js)]) == 0
    doc = json.loads(js.read_text())
    assert doc["names"] == list(ARKIT_NAMES) and doc["n_frames"] == 55
    np.testing.assert_allclose(np.array(doc["weights"]), w, atol=2e-6)


def test_fit_is_a_fit(model):
    """The fitted ARKit face is close to the head's points; a wrong fit would not be."""
    utt = canonicalize(read(str(DATA / "strumpf.pho")))
    curves = compute_curves(utt, model, fps=25.0)
    shapes = shapes_for(model)
    fit = fit_arkit(model, curves.alpha, curves.times, shapes)
    for k in (0, len(curves.times) // 2, len(curves.times) - 1):
        face = shapes.neutral + np.tensordot(fit.weights[k], shapes.shapes, axes=(0, 0))
        dist = np.linalg.norm(face - model.points(curves.alpha[k]), axis=1) * 10.0
        assert np.sqrt(np.mean(dist**2)) == pytest.approx(fit.rms_mm[k], rel=1e-9)
        # the motion itself is far larger than what is left
        motion = np.linalg.norm(model.points(curves.alpha[k]) - shapes.neutral, axis=1) * 10
        assert fit.rms_mm[k] < 0.5 * np.sqrt(np.mean(motion**2))
    # all weights zero would be much worse
    zero = np.linalg.norm(model.points(curves.alpha) - shapes.neutral, axis=2) * 10.0
    assert fit.rms_mm.mean() < 0.3 * np.sqrt((zero**2).mean(axis=1)).mean()


def test_other_points_are_refused(model):
    from dataclasses import replace

    other = replace(model, point_names=tuple(f"p{i}" for i in range(model.n_points)))
    with pytest.raises(ModelError, match="other points"):
        shapes_for(other)
    moved = replace(model, mean=model.mean * 1.05)  # as an individualized head's would be
    with pytest.raises(ModelError, match="individualized"):
        shapes_for(moved)
