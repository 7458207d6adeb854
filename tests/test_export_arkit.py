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
from festvis.export.arkit import (
    ARKIT_NAMES,
    FACE_UNIT,
    GENERATOR,
    NO_SHAPE,
    fit_arkit,
    generator_shapes,
    shapes_for,
)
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
    # the head has MakeHuman's blink face units, but speech does not blink (a blink is 1)
    assert w[:, ARKIT_NAMES.index("eyeBlinkLeft")].max() < 0.05
    js = tmp_path / "c.json"
    assert main(["-q", "curves", str(DATA / "guten_tag_wie_geht_es_ihnen.pho"), "--arkit",
                 "-o", str(js)]) == 0
    doc = json.loads(js.read_text())
    assert doc["names"] == list(ARKIT_NAMES) and doc["n_frames"] == 55
    assert list(doc["shape_origin"]) == list(ARKIT_NAMES)
    assert doc["shape_origin"]["jawOpen"] == "makehuman-face-unit"
    assert doc["shape_origin"]["jawForward"] == "festvis-generator"
    assert doc["shape_origin"]["cheekPuff"] == "none"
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


def test_face_units_are_the_shapes_of_the_bundled_head(model):
    """Where the head has an ARKit-named MakeHuman face unit, the fit's shape is that unit."""
    from festvis.model.generic.makehuman import UNITS, load_source
    from festvis.model.generic.points import head_points

    shapes = shapes_for(model)
    units, vertex = load_source().units, head_points().vertex
    np.testing.assert_array_equal(shapes.neutral, head_points().rest)
    k = ARKIT_NAMES.index("jawOpen")
    np.testing.assert_array_equal(shapes.shapes[k], units["jawOpen"][vertex])
    assert shapes.origin[k] == FACE_UNIT
    gen = generator_shapes()
    for i, name in enumerate(ARKIT_NAMES):
        if name in UNITS:
            np.testing.assert_array_equal(shapes.shapes[i], units[name][vertex])
            # tongueOut moves only the tongue, where there is no model point
            assert shapes.origin[i] == (FACE_UNIT if name != "tongueOut" else NO_SHAPE)
        elif gen.active[i]:  # the fallbacks: the generator's gesture, unchanged
            np.testing.assert_array_equal(shapes.shapes[i], gen.shapes[i])
            assert shapes.origin[i] == GENERATOR
        else:
            assert not shapes.shapes[i].any() and shapes.origin[i] == NO_SHAPE
    assert {n for n, o in zip(ARKIT_NAMES, shapes.origin, strict=True) if o == GENERATOR} == {
        "jawForward", "mouthLowerDownLeft", "mouthLowerDownRight"}
    # the generator's own jaw rotation is a different shape: the fit does not use it
    assert np.abs(gen.shapes[k] - shapes.shapes[k]).max() > 0.1


def test_face_unit_motion_is_recovered(model):
    """Points moved by 0.4 jawOpen + 0.3 mouthPucker (the face units) fit to those weights."""
    from festvis.model.generic.makehuman import load_source
    from festvis.model.generic.points import head_points

    units, vertex = load_source().units, head_points().vertex
    target = head_points().rest + 0.4 * units["jawOpen"][vertex] + 0.3 * units[
        "mouthPucker"][vertex]

    class Moved:  # the bundled head whose points are the face units' motion
        point_names, mean, basis, n_points = (model.point_names, model.mean, model.basis,
                                              model.n_points)

        def points(self, alpha):
            return target

    fit = fit_arkit(Moved(), np.zeros((1, 6)), np.zeros(1))
    w = dict(zip(ARKIT_NAMES, fit.weights[0], strict=True))
    assert w["jawOpen"] == pytest.approx(0.4, abs=0.01)
    assert w["mouthPucker"] == pytest.approx(0.3, abs=0.01)
    assert fit.rms_mm[0] < 0.05  # mm (only the ridge term's pull)


def test_report_prints_the_readme_figures(tmp_path):
    """``scripts/report_arkit_fit.py`` prints the fitting error the README quotes."""
    import re
    import subprocess
    import sys

    repo = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, str(repo / "scripts" / "report_arkit_fit.py")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    printed = re.search(r"all frames: (\d+); per-frame RMS error mean ([\d.]+) mm, median "
                        r"([\d.]+) mm, max ([\d.]+) mm", done.stdout)
    assert printed, done.stdout[-2000:]
    readme = " ".join((repo / "README.md").read_text(encoding="utf-8").split())
    quoted = re.search(r"(\d+) frames, printed by `python scripts/report_arkit_fit.py`: "
                       r"per-frame RMS \*\*([\d.]+) mm on average\*\* \(median ([\d.]+) mm, "
                       r"largest ([\d.]+) mm", readme)
    assert quoted, "the README's ARKit sentence changed: update this test with it"
    assert quoted.group(1) == printed.group(1)
    for q, p in zip(quoted.groups()[1:], printed.groups()[1:], strict=True):
        assert float(q) == pytest.approx(float(p), abs=0.006)  # the README rounds to 0.01
