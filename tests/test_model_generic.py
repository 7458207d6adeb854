"""The bundled generic head: the "Done when" criteria of the model issue.

Every phonetic criterion is checked twice: on the synthetic corpus itself and on the model's
reconstruction ``p_mean + M alpha`` of each viseme (what is rendered).
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import REPO

from festvis.model import load_model, measure
from festvis.model.generic.articulation import head_fields
from festvis.model.generic.mesh import PARTS, build_mesh
from festvis.model.generic.points import make_points
from festvis.model.generic.synthetic import (
    CONSONANTS,
    CONTEXTS,
    VOWELS,
    corpus_labels,
    generate_corpus,
)
from festvis.model.report import parameter_correlations


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def corpus():
    labels, data, _ = generate_corpus(make_points(), head_fields())
    return labels, data


@pytest.fixture(scope="module", params=["corpus", "model"])
def measured(request, model, corpus):
    """Measures (mm) by viseme label, of the raw corpus or of the model's reconstruction."""
    labels, data = corpus
    assert tuple(labels) == model.viseme_labels
    pts = data if request.param == "corpus" else model.points(model.viseme_alpha)
    m = measure(model, pts)
    return {k: dict(zip(labels, v, strict=True)) for k, v in m.items()}


def test_the_corpus_has_the_papers_visemes(model):
    labels = model.viseme_labels
    assert labels == corpus_labels()
    assert len(VOWELS) == 17 and len(CONSONANTS) == 20 and len(labels) == 1 + 17 + 20 * 4
    for v in ("a", "I", "O", "U", "E", "Y", "9", "a:", "i:", "u:", "e:", "E:", "o:", "2:",
              "y:", "@", "6", "_", "aka", "iCi", "uSu", "9n9"):
        assert model.has_viseme(v), v


def test_the_head_has_283_points_like_the_papers(model):
    assert model.n_points == 283
    assert len(model.groups["lips"]) == 30
    assert len(model.groups["eyes"]) == 8
    assert len(model.groups["teeth"]) == 2
    assert len(model.groups["larynx"]) >= 6
    assert {"jaw", "lips", "larynx"} <= set(model.guides.values())
    names = model.point_names
    assert any(n.startswith("jawline") for n in names) and "pogonion" in names
    assert "nose_tip" in names and any(n.startswith("perioral") for n in names)


def test_the_bundled_head_says_it_is_synthetic(model):
    assert model.synthetic is True
    assert "synthetic" in model.metadata["source"]
    assert "MakeHuman" in model.metadata["source"] and "CC0" in model.metadata["source"]
    assert "CC0" in model.metadata["licence"]["geometry"]
    assert "CC0" in model.metadata["licence"]["face_units"]
    assert model.metadata["units"] == "cm"
    assert model.metadata["festvis_version"]


def test_bilabials_close_the_lips_in_every_context(measured):
    for c in "pbm":
        for ctx in CONTEXTS:
            assert measured["lip_aperture_mm"][ctx + c + ctx] <= 1.0, ctx + c + ctx


def test_long_a_is_the_most_open_vowel(measured):
    assert measured["lip_aperture_mm"]["a:"] >= 12.0
    jaw = {v: measured["jaw_opening_mm"][v] for v in VOWELS}
    assert max(jaw, key=jaw.get) == "a:"


def test_i_is_spread(measured):
    assert measured["lip_width_mm"]["i:"] > measured["lip_width_mm"]["_"]


def test_rounded_vowels_protrude_and_narrow_the_lips(measured):
    for v in ("u:", "o:", "y:", "2:"):
        assert measured["lip_protrusion_mm"][v] >= measured["lip_protrusion_mm"]["_"] + 4.0, v
        assert measured["lip_width_mm"][v] < measured["lip_width_mm"]["_"], v


def test_labiodentals_bring_the_lower_lip_to_the_upper_teeth(measured):
    for c in "fv":
        for ctx in CONTEXTS:
            assert measured["lowerlip_teeth_mm"][ctx + c + ctx] <= 2.0, ctx + c + ctx
    # and other visemes do not
    assert measured["lowerlip_teeth_mm"]["a:"] > 5.0


def test_consonants_inherit_the_rounding_of_their_context(measured):
    for c in CONSONANTS:
        assert (measured["lip_protrusion_mm"]["u" + c + "u"]
                > measured["lip_protrusion_mm"]["i" + c + "i"]), c


#: The README's figures for the bundled head ("98.4 % of the corpus variance", "within
#: 0.76 mm RMS", "r = 0.99", "r = -0.93", "r = 0.50"), each with the margin of its last
#: printed digit. A new head updates the README and these together (the MakeHuman head of
#: issue 13 replaced the procedural one's 0.49 mm, -0.97 and 0.49; the upper-lip raise
#: turned 98.8 %, 0.80 mm, r = 1.00, -0.92 and 0.46 into these).
README_VARIANCE = 0.984
README_RMS_MM = 0.76
README_R = {("jaw1", "jaw_opening_mm"): 0.99, ("lips1", "lip_width_mm"): -0.93,
            ("lar1", "larynx_height_mm"): 0.50}


def test_six_parameters_explain_the_corpus(model, corpus):
    assert model.variance_explained.sum() == pytest.approx(README_VARIANCE, abs=0.0005)
    assert np.all(model.variance_explained > 0)
    labels, data = corpus
    err = np.linalg.norm(model.points(model.viseme_alpha) - data, axis=2) * 10.0
    rms = np.sqrt((err**2).mean(axis=1))
    assert rms.max() <= README_RMS_MM + 0.005, labels[int(np.argmax(rms))]
    np.testing.assert_allclose(rms, model.rms_error_mm, atol=1e-9)


def test_jaw1_means_jaw_opening_and_all_correlations_are_reported(model):
    corr = parameter_correlations(model)
    assert set(corr) == set(model.PARAMS)
    for p in model.PARAMS:
        assert all(np.isfinite(r) for r in corr[p].values()), p
        assert {"lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm", "jaw_opening_mm",
                "lowerlip_teeth_mm"} <= set(corr[p])
    for (param, quantity), r in README_R.items():  # the README's figures, to their digit
        assert corr[param][quantity] == pytest.approx(r, abs=0.005), (param, quantity)
    gestures = model.metadata["generator_gesture_correlations"]
    assert gestures["jaw1"]["jaw_deg"] > 0.9
    assert gestures["jaw2"]["jaw_advance_mm"] > 0.5
    assert gestures["lar1"]["larynx_mm"] > 0.3


def _first_hit(vertices, faces, origin, direction):
    """Index of the face a ray hits first (Moller-Trumbore), or -1."""
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    e1, e2 = v1 - v0, v2 - v0
    h = np.cross(direction, e2)
    a = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(a) > 1e-12
    f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
    s = origin - v0
    u = f * np.einsum("ij,ij->i", s, h)
    q = np.cross(s, e1)
    v = f * (q @ direction)
    t = f * np.einsum("ij,ij->i", e2, q)
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return int(np.argmin(np.where(hit, t, np.inf))) if hit.any() else -1


def test_an_open_mouth_shows_the_inside_and_a_closed_one_does_not(model):
    part = build_mesh().part  # the model's render vertices are the generic mesh's, in order
    assert len(part) == model.n_vertices
    ul, ll = model.landmark("lip_upper_inner_mid"), model.landmark("lip_lower_inner_mid")

    def inside_fraction(label):
        """Share of frontal rays over the mouth region that see the mouth's inside."""
        pts = model.points(model.alpha_of(label))
        yc = 0.5 * (pts[ul, 1] + pts[ll, 1])
        verts = model.render_vertices(model.alpha_of(label))
        near = np.all(np.abs(verts[model.faces][..., 1] - yc) < 2.5, axis=1)
        faces = model.faces[near]
        seen = []
        for x in np.linspace(-1.0, 1.0, 9):
            for y in np.linspace(yc - 0.4, yc + 0.4, 17):
                k = _first_hit(verts, faces, np.array([x, y, 30.0]), np.array([0.0, 0.0, -1.0]))
                seen.append(k >= 0 and "skin" not in {PARTS[p] for p in part[faces[k]]})
        return float(np.mean(seen))

    for open_ in ("a:", "a", "E:"):
        assert inside_fraction(open_) > 0.9, open_
    for closed in ("apa", "ubu", "_"):
        assert inside_fraction(closed) < 0.1, closed


def _skin_normals(vertices, faces):
    a, b, c = (vertices[..., faces[:, i], :] for i in range(3))
    return np.cross(b - a, c - a)


def test_no_skin_triangle_turns_over_between_rest_and_any_viseme(model):
    """No fold: every skin triangle of the rendered head keeps its orientation in every viseme
    (its normal turns by less than 90 degrees from the rest position)."""
    part = build_mesh().part
    faces = model.faces[np.all(part[model.faces] == PARTS.index("skin"), axis=1)]
    v = model.render_vertices(model.viseme_alpha)
    rest = _skin_normals(v[model.viseme_labels.index("_")], faces)
    for i, label in enumerate(model.viseme_labels):
        n = _skin_normals(v[i], faces)
        turned = np.einsum("ij,ij->i", rest, n) <= 0
        assert not turned.any(), (label, int(turned.sum()))


def test_the_neck_moves_less_than_the_chin(model):
    """Skin below the jaw line is not carried by the mandible: where the jaw opens (the chin
    moves 8 mm or more) the neck moves at most a quarter as far as the chin. Why a quarter: the
    neck skin follows only the larynx (its height varies by a few mm in speech) and is
    stretched a little by the jaw; the chin moves 10-20 mm at the open vowels. The jaw alone
    (jaw1, everything else at rest) moves the neck by less than a tenth of the chin."""
    mesh = build_mesh()
    v0 = mesh.vertices
    neck = ((mesh.part == PARTS.index("skin")) & (v0[:, 1] < -12.5) & (v0[:, 2] > -9.5)
            & (np.abs(v0[:, 0]) < 4.0))
    assert neck.sum() >= 30
    chin = model.landmark("pogonion")
    rest = model.viseme_labels.index("_")

    def moves(alpha):
        v = model.render_vertices(np.stack([model.viseme_alpha[rest], alpha]))
        p = model.points(np.stack([model.viseme_alpha[rest], alpha]))
        return (np.linalg.norm(v[1, neck] - v[0, neck], axis=1).max(),
                np.linalg.norm(p[1, chin] - p[0, chin]))

    opened = 0
    for i, label in enumerate(model.viseme_labels):
        neck_mm, chin_mm = (10 * x for x in moves(model.viseme_alpha[i]))
        if chin_mm >= 8.0:
            opened += 1
            assert neck_mm <= 0.25 * chin_mm, (label, neck_mm, chin_mm)
    assert opened >= 10
    jaw_only = model.viseme_alpha[rest].copy()
    jaw_only[0] = model.alpha_of("a:")[0]
    neck_mm, chin_mm = (10 * x for x in moves(jaw_only))
    assert chin_mm >= 10.0 and neck_mm <= 0.1 * chin_mm, (neck_mm, chin_mm)


def test_render_mesh_is_well_formed(model):
    assert model.faces.min() >= 0 and model.faces.max() < model.n_vertices
    assert model.uv.shape == (model.n_vertices, 2)
    assert model.uv.min() >= 0 and model.uv.max() <= 1
    np.testing.assert_allclose(model.binding.weights.sum(axis=1), 1.0, atol=1e-9)
    v = model.render_vertices(model.viseme_alpha)
    assert v.shape == (len(model.viseme_labels), model.n_vertices, 3)
    follow = model.render_from_points(model.points(model.viseme_alpha))
    moving = ~model.fixed_vertices
    np.testing.assert_allclose(v[:, moving], follow[:, moving], atol=1e-9)
    # the skull and the shoulders stay where the mean shape puts them (the points' motion
    # would have moved them by up to 0.63 mm: the eyeballs)
    assert np.array_equal(v[:, ~moving], np.broadcast_to(model.render_mean[~moving],
                                                         v[:, ~moving].shape))
    assert 0.02 < np.linalg.norm(v - follow, axis=2).max() < 0.07
    # consistently wound: no directed edge is used twice (a flipped triangle would share an
    # edge with a neighbour in the same direction) ...
    f = model.faces
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)
    # ... and outwards: the forehead and cheeks are counter-clockwise seen from the front
    rest = v[0]
    a, b, c = (rest[f[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    skin = np.all(build_mesh().part[f] == PARTS.index("skin"), axis=1)
    ax = np.abs(a[:, 0])
    forehead = (a[:, 1] > 1.5) & (a[:, 1] < 4.0) & (ax < 4.0)
    cheeks = (a[:, 1] > -5.0) & (a[:, 1] < -2.0) & (ax > 2.5) & (ax < 5.5)
    face = skin & (a[:, 2] > -4.0) & (forehead | cheeks)
    assert face.sum() > 150
    assert np.mean(n[face, 2] > 0) > 0.98


def test_the_corpus_generator_is_deterministic(corpus):
    _, again, _ = generate_corpus(make_points(), head_fields())
    assert np.array_equal(again, corpus[1])


def _build(out) -> bytes:
    script = str(REPO / "scripts" / "build_generic_head.py")
    proc = subprocess.run([sys.executable, script, "-o", str(out)], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out.read_bytes()


def test_the_build_script_gives_the_same_bytes_on_every_run(tmp_path):
    """A fresh run of the build script reproduces the committed file (an earlier run) byte for
    byte. Where another CPU's BLAS rounds differently, the arrays must agree to 1e-9 and two
    fresh runs there must still agree byte for byte."""
    fresh = _build(tmp_path / "a.npz")
    shipped = REPO / "festvis" / "assets" / "generic_head.npz"
    if fresh == shipped.read_bytes():
        return
    assert fresh == _build(tmp_path / "b.npz")
    with np.load(tmp_path / "a.npz") as a, np.load(shipped) as b:
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            if a[key].dtype.kind == "f":
                np.testing.assert_allclose(a[key], b[key], atol=1e-9, err_msg=key)
            elif key != "metadata":
                assert np.array_equal(a[key], b[key]), key


def test_model_bytes_do_not_depend_on_when_they_are_written(model):
    from festvis.model.modelfile import model_bytes

    first = model_bytes(model)
    time.sleep(1.1)  # no clock time goes into the archive
    assert model_bytes(model) == first


def test_the_readme_corpus_command_leaves_the_packaged_head_alone(tmp_path):
    # README: `python scripts/build_generic_head.py --corpus-out DIR` writes the corpus only
    shipped = REPO / "festvis" / "assets" / "generic_head.npz"
    before = (shipped.stat().st_mtime_ns, shipped.read_bytes())
    script = str(REPO / "scripts" / "build_generic_head.py")
    proc = subprocess.run([sys.executable, script, "--corpus-out", str(tmp_path / "corpus")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (shipped.stat().st_mtime_ns, shipped.read_bytes()) == before
    assert "left as it is" in proc.stdout
    assert any((tmp_path / "corpus").iterdir())
