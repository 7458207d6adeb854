"""festvis individualize: landmarks, scaling, projections and the ground-truth test.

The ground truth: a target head made by a known smooth deformation of the generic
head (festvis.individualize.synthetic.smooth_deformation) is rendered from the front
and from the speaker's right with festvis's renderer; its reference points are
projected into those photos with 1 px noise; ``festvis individualize`` must recover
the target's 3D points, far better than scaling the base head.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from festvis.cli import main
from festvis.errors import InputError, ModelError
from festvis.individualize.build import scaled_base
from festvis.individualize.landmarks import (
    Landmarks,
    ViewLandmarks,
    landmarks_from_json,
    read_landmarks,
    to_model_units,
    write_landmarks,
)
from festvis.individualize.projections import merge, neutral_points, project
from festvis.individualize.reference import load_reference_points, points_for, resolve
from festvis.individualize.synthetic import (
    make_synthetic_person,
    target_model,
    write_synthetic_person,
)
from festvis.model import load_model, measure_alpha

#: Accuracy of the recovered 3D points (RMS over all points), mm: the README states 1.26
#: (neutral) and 1.23 (all visemes) and that the tests check < 1.4 mm; a new base head
#: (or method) updates the README's figures and these bounds together.
NEUTRAL_RMS_MM = 1.4
VISEMES_RMS_MM = 1.4


@pytest.fixture(scope="module")
def model():
    return load_model()


def _rms_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))) * 10.0)


# ---------------------------------------------------------------------- reference points
def test_reference_points_resolve_to_distinct_model_points(model):
    neutral = neutral_points(model)
    anchors = resolve(model, neutral)
    refs = load_reference_points()
    assert set(anchors) == {p.name for p in refs}
    np.testing.assert_allclose(anchors["nose_root"].position, 0.0, atol=0.05)  # the origin
    for view in ("front", "profile"):
        for side in ("left", "right"):
            names = [p.name for p in points_for(view, side, refs)]
            proj = project(np.array([anchors[n].position for n in names]), view)
            d = np.linalg.norm(proj[:, None] - proj[None], axis=-1) + np.eye(len(names)) * 99
            assert d.min() > 0.2, f"two {view} reference points coincide"
    front = {p.name for p in points_for("front", "right", refs)}
    right = {p.name for p in points_for("profile", "right", refs)}
    left = {p.name for p in points_for("profile", "left", refs)}
    assert {"eye_outer_left", "eye_outer_right", "lip_corner_left", "chin"} <= front
    assert "lip_corner_right" in right and "lip_corner_left" not in right
    assert "lip_corner_left" in left and "eye_outer_right" not in left
    # the anatomy is where it should be
    p = {n: a.position for n, a in anchors.items()}
    assert p["nose_tip"][2] > p["upper_lip"][2] > p["chin"][2] - 1.0
    assert p["eye_outer_left"][0] > p["eye_inner_left"][0] > 0 > p["eye_inner_right"][0]
    assert p["head_top"][1] > 5 and p["head_back"][2] < -10 and p["chin"][1] < p["lower_lip"][1]


def test_a_model_without_a_landmark_is_refused(model):
    import dataclasses

    crippled = dataclasses.replace(
        model, landmarks={k: v for k, v in model.landmarks.items() if k != "lip_corner_left"},
        point_names=tuple("p" if n == "lip_corner_left" else n for n in model.point_names))
    with pytest.raises(ModelError, match="lip_corner_left"):
        resolve(crippled, neutral_points(model))


# ---------------------------------------------------------------------- landmark files
def _doc(**over):
    doc = {"format": "festvis-landmarks", "version": 1,
           "front": {"size": [100, 200], "points": {"nose_root": [50, 60], "chin": [50, 160],
                                                    "eye_outer_left": [80, 62]}},
           "profile": {"size": [100, 200], "side": "right",
                       "points": {"nose_root": [40, 60], "chin": [45, 150]}}}
    doc.update(over)
    return doc


def test_landmark_files_round_trip(tmp_path):
    lm = landmarks_from_json(_doc(known_distance={"view": "front", "from": "nose_root",
                                                  "to": "chin", "cm": 11.0}))
    path = tmp_path / "lm.json"
    write_landmarks(path, lm)
    again = read_landmarks(path)
    assert again == lm
    assert again.known_distance.cm == 11.0 and again.side == "right"


@pytest.mark.parametrize(("text", "message"), [
    ("{\n  \"format\": \"festvis-landmarks\",\n  oops\n}", r"lm.json:3: not valid JSON"),
    (json.dumps({"format": "other"}), "not a festvis landmark file"),
    (json.dumps(_doc(version=7)), "version 7"),
    (json.dumps({k: v for k, v in _doc().items() if k != "profile"}), "no 'profile' view"),
    (json.dumps(_doc(front={"size": [100, 200], "points": {"chin": [500, 10]}})),
     r"'front.points.chin' = \[500, 10\] lies outside the 100x200 image"),
    (json.dumps(_doc(front={"size": [100.5, 200], "points": {}})), "whole pixels"),
    (json.dumps(_doc(front={"size": [100, 200], "points": {"chin": [1, "a"]}})),
     "is not a number"),
    (json.dumps(_doc(profile={"size": [10, 20], "side": "up", "points": {}})), "side"),
    (json.dumps(_doc(known_distance={"view": "front", "from": "nose_root", "to": "nose_tip",
                                     "cm": 3})), "known_distance.to"),
    (json.dumps(_doc(known_distance={"view": "front", "from": "nose_root", "to": "chin",
                                     "cm": -3})), "must be positive"),
])
def test_bad_landmark_files_are_reported_with_the_file(tmp_path, text, message):
    path = tmp_path / "lm.json"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as err:
        read_landmarks(path)
    assert str(path) in str(err.value)


def test_scaling_to_cm_with_the_origin_at_the_nose_root():
    # 20 px per cm in the front photo, 25 px per cm in a right profile
    front = ViewLandmarks((400, 600), {"nose_root": (200, 100), "chin": (200, 320),
                                       "eye_outer_left": (290, 110)})
    profile = ViewLandmarks((400, 600), {"nose_root": (150, 80), "chin": (155, 355),
                                         "nose_tip": (212.5, 192.5)})
    from festvis.individualize.landmarks import KnownDistance

    lm = Landmarks(front, profile, "right", KnownDistance("front", "nose_root", "chin", 11.0))
    s = to_model_units(lm, {}, {})
    assert s.scale["front"] == pytest.approx(0.05)
    np.testing.assert_allclose(s.front["chin"], [0.0, -11.0])
    np.testing.assert_allclose(s.front["eye_outer_left"], [4.5, -0.5])  # x to the left, y up
    assert s.scale["profile"] == pytest.approx(0.04)  # from the chin's height in both photos
    np.testing.assert_allclose(s.profile["nose_tip"], [2.5, -4.5])  # (z, y): face looks right
    left = to_model_units(Landmarks(front, profile, "left", lm.known_distance), {}, {})
    np.testing.assert_allclose(left.profile["nose_tip"], [-2.5, -4.5])
    np.testing.assert_allclose(s.to_pixels("profile", s.profile["nose_tip"]), [212.5, 192.5])
    # without a known distance the base model gives the scale (least squares)
    base = {"chin": np.array([0.0, -10.0]), "eye_outer_left": np.array([4.0, -0.4])}
    free = to_model_units(Landmarks(front, profile, "right"), base, {})
    assert free.scale["front"] == pytest.approx(
        (220 * 10 + 90 * 4 + 10 * 0.4) / (220**2 + 90**2 + 10**2))


def test_projections_and_merge():
    pts = np.array([[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]])
    np.testing.assert_array_equal(project(pts, "front"), [[1, 2], [-4, 5]])
    np.testing.assert_array_equal(project(pts, "profile"), [[3, 2], [-6, 5]])
    np.testing.assert_allclose(merge(project(pts, "front"), project(pts, "profile")), pts)
    np.testing.assert_allclose(merge(np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]]), 0.25),
                               [[1.0, 3.5, 3.0]])


# ---------------------------------------------------------------------- ground truth
@pytest.fixture(scope="module")
def person(model, tmp_path_factory):
    d = tmp_path_factory.mktemp("person")
    synthetic = make_synthetic_person(model, noise_px=1.0, seed=0)
    return synthetic, write_synthetic_person(synthetic, d)


@pytest.fixture(scope="module")
def individualized(person, tmp_path_factory):
    """Run ``festvis individualize`` on the synthetic photos (frontal texture)."""
    _, paths = person
    out = tmp_path_factory.mktemp("out") / "person.npz"
    rc = main(["individualize", "--front", str(paths["front"]), "--profile",
               str(paths["profile"]), "--landmarks", str(paths["landmarks"]), "-o", str(out)])
    assert rc == 0
    return load_model(out)


def test_individualize_recovers_the_target_head(model, person, individualized, capsys):
    truth, _ = person
    new = individualized
    neutral_err = _rms_mm(new.points(new.alpha_of("_")), truth.neutral)
    visemes_err = _rms_mm(new.points(new.viseme_alpha), truth.visemes)
    # the baseline: the base head scaled (least squares) to the same landmarks
    from festvis.individualize.build import reference_positions
    from festvis.individualize.landmarks import to_model_units as scale_of

    _, base_proj = reference_positions(model, neutral_points(model), "right")
    scaled = scale_of(truth.landmarks, base_proj["front"], base_proj["profile"])
    base = scaled_base(model, scaled, "right")
    factor = float(np.sum(base * neutral_points(model)) / np.sum(neutral_points(model) ** 2))
    base_err = _rms_mm(base, truth.neutral)
    base_visemes_err = _rms_mm(factor * model.points(model.viseme_alpha), truth.visemes)
    with capsys.disabled():
        print(f"\n[individualize ground truth] RMS error, mm: neutral {neutral_err:.2f}, "
              f"all {len(new.viseme_labels)} visemes {visemes_err:.2f}; baseline (scaled base "
              f"head, x{factor:.3f}): neutral {base_err:.2f}, visemes {base_visemes_err:.2f}")
    assert neutral_err < NEUTRAL_RMS_MM
    assert visemes_err < VISEMES_RMS_MM
    assert neutral_err < 0.5 * base_err and visemes_err < 0.5 * base_visemes_err
    meta = new.metadata["individualized"]
    assert meta["method"] == "incremental" and meta["texture"] == "frontal"
    assert "known distance" in meta["scale_source"]["front"]


def test_the_visemes_keep_their_articulation(model, individualized):
    new = individualized
    bilabials = [lab for lab in ("aba", "apa", "ama", "ibi", "ubu", "9b9") if new.has_viseme(lab)]
    assert bilabials, "the corpus has bilabial visemes"
    for lab in bilabials:
        base = measure_alpha(model, model.alpha_of(lab))["lip_aperture_mm"]
        got = measure_alpha(new, new.alpha_of(lab))["lip_aperture_mm"]
        assert got <= base + 0.5, f"{lab}: lips no longer closed ({got:.2f} mm)"
    base_a = measure_alpha(model, model.alpha_of("a:"))
    new_a = measure_alpha(new, new.alpha_of("a:"))
    rest = measure_alpha(new, new.alpha_of("_"))
    assert new_a["lip_aperture_mm"] > 0.6 * base_a["lip_aperture_mm"] > 0
    assert new_a["jaw_opening_mm"] > rest["jaw_opening_mm"] + 0.5 * (
        base_a["jaw_opening_mm"] - measure_alpha(model, model.alpha_of("_"))["jaw_opening_mm"])
    # the person's mouth is about as much wider as the face: lip width follows the x scale
    assert new_a["lip_width_mm"] == pytest.approx(base_a["lip_width_mm"] * 1.02, rel=0.08)


def test_the_individualized_model_renders(individualized, person, tmp_path):
    from PIL import Image

    from festvis.model import save_model

    path = tmp_path / "person.npz"
    save_model(individualized, path)
    pho = tmp_path / "aba.pho"
    pho.write_text("_ 100\na: 250\nb 90\na: 250\n_ 100\n")
    frames = tmp_path / "frames"
    rc = main(["render", str(pho), "--head", str(path), "-o", f"{frames}/", "--size", "160x200",
               "--fps", "10", "--silent"])
    assert rc == 0
    images = sorted(frames.glob("*.png"))
    assert len(images) == 8
    arr = np.stack([np.asarray(Image.open(p).convert("RGB"), dtype=float) for p in images])
    background = arr[:, 0, 0].mean(axis=0)
    head = np.any(np.abs(arr[0] - background) > 20, axis=-1)
    assert 0.15 < head.mean() < 0.9  # a head fills the frame
    assert np.abs(arr[2] - arr[4]).mean() > 0.05  # /a:/ and /b/ look different


def test_the_individualized_head_keeps_its_fixed_vertices_at_its_neutral(model, individualized):
    """The skull and shoulders stay still in the new head too, and its neutral is the
    fitted mesh, the fixed vertices included (they stay where the new mean shape puts
    them, which is made that neutral)."""
    from types import SimpleNamespace

    from festvis.individualize.build import _assemble, _render_mesh
    from festvis.model.guided_pca import guided_pca

    new = individualized
    assert new.fixed_vertices.shape == (new.n_vertices,)  # the new mesh's (seams split)
    assert 0.3 < new.fixed_vertices.mean() < 0.7
    assert not new.fixed_vertices[new.tongue_rig.vertices].any()
    assert not np.asarray(new.render_basis)[:, new.fixed_vertices].any()
    # a new corpus (the base's, wider by 5 %) and a fitted neutral mesh: exact at rest
    corpus = model.points(model.viseme_alpha) * np.array([1.05, 1.0, 1.0])
    guides = [model.groups[model.guides[name]] for name in model.PARAMS]
    result = guided_pca(corpus, guides, names=model.PARAMS)
    rest = result.alpha[list(model.viseme_labels).index("_")]
    fitted = model.render_from_points(result.reconstruct(rest))
    keep = np.arange(model.n_vertices)
    tex = SimpleNamespace(vertex_map=keep, faces=model.faces, uv=model.uv, image=model.texture)
    head = _assemble(model, result, _render_mesh(model, result, fitted, tex),
                     {"base_model": "bundled", "landmarks": "none"}, keep)
    assert np.abs(rest).max() > 0.1  # the rest position is not the mean shape
    np.testing.assert_allclose(head.render_vertices(rest), fitted, atol=1e-9)


def test_the_individualized_head_keeps_its_tongue(model, individualized):
    """The tongue rig carries over, its limits moved with the upper incisor."""
    from festvis.model.tongue_rig import LIMITS

    rig, base = individualized.tongue_rig, model.tongue_rig
    assert rig is not None and len(rig.vertices) >= len(base.vertices)
    # the tip is the base's tip vertex (its seam copy): the same displacement per mm
    assert np.array_equal(rig.basis[:, rig.reference[0]], base.basis[:, base.reference[0]])
    ui = model.landmarks["upper_incisor"]
    shift = individualized.mean[ui] - model.mean[ui]
    for name in LIMITS:
        axis = 1 if name.endswith("_y") else 2
        assert rig.limit(name) == pytest.approx(base.limit(name) + shift[axis])


def test_cylindrical_texture_keeps_the_sides_of_the_face(model, person, individualized,
                                                         tmp_path):
    """Rendered from the side, the cylindrical texture matches the profile photo better."""
    from festvis.render.animate import RenderOptions, render_still

    truth, paths = person
    out = tmp_path / "cyl.npz"
    rc = main(["individualize", "--front", str(paths["front"]), "--profile",
               str(paths["profile"]), "--landmarks", str(paths["landmarks"]), "--texture",
               "cylindrical", "--texture-size", "512x512", "--method", "direct", "-o",
               str(out)])
    assert rc == 0
    cyl = load_model(out)
    # the atlas: the 512 x 512 cylindrical texture over the base texture (hidden parts)
    assert cyl.texture.shape[1] == 512 and cyl.texture.shape[0] > 512
    assert cyl.metadata["individualized"]["base_textured_triangles"] > 0
    assert cyl.metadata["individualized"]["texture"] == "cylindrical"
    opts = RenderOptions(view="profile", size=(240, 320), fov_y=2.0)
    photo = render_still(target_model(model, truth), None, opts).astype(float)
    head = np.any(np.abs(photo - photo[0, 0]) > 10, axis=-1)
    wrong = {}  # share of the head's pixels off by more than 30 grey levels
    for name, m in (("frontal", individualized), ("cylindrical", cyl)):
        img = render_still(m, None, opts).astype(float)
        wrong[name] = float((np.abs(img - photo).mean(axis=-1)[head] > 30).mean())
    assert wrong["cylindrical"] < 0.6 * wrong["frontal"], wrong


# ---------------------------------------------------------------------- CLI errors
def test_cli_reports_bad_landmarks_on_one_line(person, tmp_path, capsys):
    truth, paths = person
    doc = json.loads(paths["landmarks"].read_text())
    del doc["front"]["points"]["chin"]
    bad = tmp_path / "missing.json"
    bad.write_text(json.dumps(doc))
    out = tmp_path / "x.npz"
    args = ["individualize", "--front", str(paths["front"]), "--profile", str(paths["profile"]),
            "-o", str(out)]
    assert main([*args, "--landmarks", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: the front photo lacks reference point(s) chin" in err
    assert err.count("\n") == 1 and not out.exists()
    assert main([*args, "--landmarks", str(paths["landmarks"]), "--side", "left"]) == 2
    assert "contradicts" in capsys.readouterr().err
    # the usual marking mistakes: left and right swapped, the profile's side wrong
    swapped = json.loads(paths["landmarks"].read_text())
    pts = swapped["front"]["points"]
    pts["eye_outer_left"], pts["eye_outer_right"] = pts["eye_outer_right"], pts["eye_outer_left"]
    bad.write_text(json.dumps(swapped))
    assert main([*args, "--landmarks", str(bad)]) == 2
    assert "eye_outer_left lies left of eye_outer_right" in capsys.readouterr().err
    mirrored = json.loads(paths["landmarks"].read_text())
    width = mirrored["profile"]["size"][0]
    mirrored["profile"]["points"] = {k: [width - x, y] for k, (x, y)
                                     in mirrored["profile"]["points"].items()}
    bad.write_text(json.dumps(mirrored))
    assert main([*args, "--landmarks", str(bad)]) == 2
    assert "shows the speaker's left side" in capsys.readouterr().err
    small = tmp_path / "small.png"
    from PIL import Image

    Image.fromarray(truth.front[::2, ::2]).save(small)
    assert main(["individualize", "--front", str(small), "--profile", str(paths["profile"]),
                 "--landmarks", str(paths["landmarks"]), "-o", str(out)]) == 2
    assert "the front photo is 240x320 pixels" in capsys.readouterr().err
    assert main(["individualize", "--front", str(tmp_path / "none.png"), "--profile",
                 str(paths["profile"]), "--landmarks", str(paths["landmarks"]), "-o",
                 str(out)]) == 2
    assert "no such photo" in capsys.readouterr().err
    assert main(["individualize", "--front", str(paths["front"]), "--profile",
                 str(paths["profile"]), "--landmarks", str(paths["landmarks"]), "--texture",
                 "cylindrical", "--texture-size", "big", "-o", str(out)]) == 2
    assert "--texture-size 'big'" in capsys.readouterr().err
    assert not out.exists()
    # Regression: -o person.xyz wrote a model under a name no command loads as one.
    assert main([*args[:-2], "--landmarks", str(paths["landmarks"]), "-o",
                 str(tmp_path / "person.xyz")]) == 2
    assert "person.xyz: a model file is written as .npz" in capsys.readouterr().err
    assert not (tmp_path / "person.xyz").exists()


# ---------------------------------------------------------------------- texture helpers
def test_rasterize_covers_exactly_the_texel_centres_inside_each_triangle():
    from festvis.individualize.texture import rasterize

    rng = np.random.default_rng(5)
    coords = rng.uniform(-2, 22, size=(30, 2))
    faces = rng.integers(0, 30, size=(25, 3))
    texels, face, bary = rasterize(coords, faces, (20, 16))
    got = {(int(f), int(r), int(c)) for (r, c), f in zip(texels, face, strict=True)}
    expected = set()
    for fi, (a, b, c) in enumerate(faces):
        pa, pb, pc = coords[a], coords[b], coords[c]
        d = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1])
        if abs(d) < 1e-12:
            continue
        for r in range(16):
            for col in range(20):
                x, y = col + 0.5, r + 0.5
                l1 = ((x - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (y - pa[1])) / d
                l2 = ((pb[0] - pa[0]) * (y - pa[1]) - (x - pa[0]) * (pb[1] - pa[1])) / d
                if min(l1, l2, 1 - l1 - l2) >= -1e-9:
                    expected.add((fi, r, col))
    assert got == expected
    # the barycentric coordinates give back the texel centres
    centre = np.einsum("mk,mkc->mc", bary, coords[faces[face]])
    np.testing.assert_allclose(centre, texels[:, ::-1] + 0.5, atol=1e-9)


def test_a_triangle_behind_another_is_hidden():
    from festvis.individualize.texture import outer_faces

    coords = np.array([[1.0, 1.0], [9.0, 1.0], [5.0, 9.0]] * 2 + [[12.0, 2.0], [18.0, 2.0],
                                                                   [15.0, 8.0]])
    depth = np.array([1.0, 1.0, 1.0, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])  # cm towards the viewer
    faces = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    np.testing.assert_array_equal(outer_faces(coords, depth, faces, (20, 10)),
                                  [True, False, True])


def test_transfer_displacement_keeps_the_base_articulation(model, person, individualized,
                                                           tmp_path):
    """``--transfer displacement``: each viseme is the base's plus the neutral displacement.

    So the articulation (viseme minus neutral) is the base head's own, to the precision
    of the models' reconstructions, where ``field`` (the default) carries it through the
    deformation and changes it with the person's shape.
    """
    _, paths = person
    out = tmp_path / "displaced.npz"
    assert main(["-q", "individualize", "--front", str(paths["front"]), "--profile",
                 str(paths["profile"]), "--landmarks", str(paths["landmarks"]),
                 "--transfer", "displacement", "-o", str(out)]) == 0
    displaced = load_model(out)
    assert displaced.metadata["individualized"]["transfer"] == "displacement"
    assert individualized.metadata["individualized"]["transfer"] == "field"

    def articulation(m):
        return m.points(m.viseme_alpha) - m.points(m.alpha_of("_"))[None]

    base = articulation(model)
    kept = _rms_mm(articulation(displaced), base)
    carried = _rms_mm(articulation(individualized), base)
    assert kept < 0.5 and carried > 2 * kept, (kept, carried)
    # the neutral head is the same person in both: only the visemes are made differently
    assert _rms_mm(displaced.points(displaced.alpha_of("_")),
                   individualized.points(individualized.alpha_of("_"))) < 0.3
