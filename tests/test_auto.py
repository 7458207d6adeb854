"""Automatic landmarks: ``festvis individualize FRONT [PROFILE] --auto`` (festvis[auto]).

The face models run for real on LiteRT (the ``auto`` extra, part of the ``test`` extra);
without the runtime these tests skip, and under CI (``FESTVIS_REQUIRE_TOOLS=1``) fail.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import require_module

from festvis.model import load_model, measure_alpha

REPO = Path(__file__).resolve().parents[1]


def _require_runtime() -> None:
    require_module("ai_edge_litert", "auto")


@pytest.fixture(scope="module")
def model():
    """The bundled (MakeHuman) head, whose reference points the fitted mesh combinations of
    ``festvis/individualize/mesh_points.toml`` are for."""
    return load_model(None)


@pytest.fixture(scope="module")
def astronaut():
    require_module("skimage", "test")
    from skimage import data

    return data.astronaut()


@pytest.fixture(scope="module")
def bundled_render(model):
    """The bundled head rendered at 512x512, with the true (noise-free) points."""
    from festvis.individualize.synthetic import make_synthetic_person

    return make_synthetic_person(model, size=(512, 512), noise_px=0.0,
                                 deformation=lambda p: np.asarray(p, float),
                                 texture=model.texture)


@pytest.fixture(scope="module")
def person(model):
    from festvis.individualize.synthetic import make_synthetic_person

    return make_synthetic_person(model, noise_px=0.0)


def test_model_files_are_the_recorded_ones():
    models = REPO / "festvis" / "individualize" / "models"
    source = (models / "SOURCE.md").read_text()
    for name in ("face_detection_short_range.tflite", "face_landmark.tflite"):
        digest = hashlib.sha256((models / name).read_bytes()).hexdigest()
        assert digest in source, name
    assert "Apache License" in (models / "LICENSE-mediapipe.txt").read_text()


def test_the_fitted_mesh_points_follow_the_mesh_under_a_similarity():
    """Weights summing to 1 and a depth along the face normal: moving, turning in the image
    plane and scaling the mesh moves every feature point the same way (no runtime needed)."""
    from festvis.individualize.auto import (
        MESH_VERTEX,
        FaceMesh,
        mesh_point_table,
        mesh_reference_points,
    )

    table = mesh_point_table()
    assert set(table) == set(MESH_VERTEX)
    for name, m in table.items():
        assert m.vertices[0] == MESH_VERTEX[name] and abs(sum(m.weights) - 1) < 1e-3
        assert max(abs(w) for w in m.weights[1:]) < 1.5, name  # near the anatomical vertex
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(468, 3)) * [40, 50, 10] + [200, 220, 0]
    a, s, shift = 0.3, 1.7, np.array([15.0, -8.0])
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    moved = pts.copy()
    moved[:, :2] = s * pts[:, :2] @ rot.T + shift
    moved[:, 2] = s * pts[:, 2]
    before = mesh_reference_points(FaceMesh(pts, 1.0, 1.0, (400, 400)))
    after = mesh_reference_points(FaceMesh(moved, 1.0, 1.0, (400, 400)))
    for n in table:
        assert np.allclose(after[n], s * rot @ before[n] + shift, atol=1e-6), n


def test_the_fitted_table_is_only_used_for_the_head_it_was_fitted_for(model):
    """The bundled head gets the fitted table; another head (the procedural one that was
    bundled until issue 13) the anatomical vertices and a note saying why."""
    from festvis.individualize.auto import MESH_VERTEX, mesh_point_table, table_for
    from festvis.individualize.build import reference_positions
    from festvis.individualize.projections import neutral_points

    def front(m):
        return reference_positions(m, neutral_points(m), "right")[1]["front"]

    table, note = table_for(front(model))
    assert note is None and table == mesh_point_table()
    other = load_model(Path(__file__).parent / "data" / "procedural_head_2026-12-16.npz")
    table, note = table_for(front(other))
    assert "fitted for another base head" in note and "mm RMS" in note
    assert {n: m.vertices for n, m in table.items()} == {n: (k,) for n, k in
                                                         MESH_VERTEX.items()}


def test_a_synthetic_person_can_be_photographed_speaking(model, person):
    """The articulated test renders of fit_mesh_points.py: the points are marked where the
    pose puts them; the ground truth stays the neutral head."""
    from festvis.individualize.synthetic import make_synthetic_person

    speaking = make_synthetic_person(model, noise_px=0.0, alpha=model.alpha_of("a:"))
    rest, a = person.landmarks.front.points, speaking.landmarks.front.points
    assert a["lower_lip"][1] > rest["lower_lip"][1] + 5 and a["chin"][1] > rest["chin"][1] + 3
    # (the camera frames the posed head: the open jaw moves the framing by a pixel)
    assert np.allclose(a["eye_outer_left"], rest["eye_outer_left"], atol=1.5)
    assert np.array_equal(speaking.neutral, person.neutral)
    assert not np.array_equal(speaking.front, person.front)


def test_a_bad_mesh_point_file_is_a_model_error(tmp_path):
    from festvis.errors import ModelError
    from festvis.individualize.auto import MESH_POINTS_FILE, mesh_point_table

    bad = tmp_path / "mesh_points.toml"
    bad.write_text(MESH_POINTS_FILE.read_text().replace("weights = [", "weights = [0.5, ", 1))
    with pytest.raises(ModelError, match="sum to 1"):
        mesh_point_table(bad)


def test_without_the_extra_auto_fails_with_one_line_naming_it(tmp_path, astronaut):
    from PIL import Image

    photo = tmp_path / "front.png"
    Image.fromarray(astronaut).save(photo)
    out = tmp_path / "p.npz"
    hide = ("import sys\n"
            "class Hide:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'ai_edge_litert' or name.startswith('ai_edge_litert.'):\n"
            "            raise ImportError('hidden')\n"
            "sys.meta_path.insert(0, Hide())\n"
            "from festvis.cli import main\n"
            f"sys.exit(main(['individualize', {str(photo)!r}, '--auto', '-o', {str(out)!r}]))\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-c", hide], capture_output=True, text=True, env=env,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "festvis[auto]" in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_the_face_is_found_in_a_real_photo(astronaut):
    _require_runtime()
    from festvis.individualize.facemesh import detect_faces, find_face_mesh

    dets = detect_faces(astronaut)
    assert len(dets) == 1 and dets[0].score > 0.8
    mesh = find_face_mesh(astronaut)
    assert mesh.points.shape == (468, 3) and mesh.score > 0.9
    # the astronaut's face: eyes level at y ~ 100 px, 60 px apart, the nose between them
    re, le, tip = mesh.points[33, :2], mesh.points[263, :2], mesh.points[4, :2]
    assert 50 < le[0] - re[0] < 75 and abs(le[1] - re[1]) < 6
    assert re[0] < tip[0] < le[0] and tip[1] > re[1] + 15
    # the same photo gives the same points (the reference kernels are deterministic)
    again = find_face_mesh(astronaut)
    assert np.array_equal(again.points, mesh.points)


def test_no_face_is_a_clear_error():
    _require_runtime()
    from festvis.individualize.facemesh import NoFaceError, find_face_mesh

    grey = np.full((256, 256, 3), 128, dtype=np.uint8)
    with pytest.raises(NoFaceError, match="no face"):
        find_face_mesh(grey, source="grey.png")


def test_frontal_points_on_a_render_of_the_bundled_head(model, bundled_render):
    """The figures the README reports (scripts/individualize_auto.py prints them)."""
    _require_runtime()
    from festvis.individualize.auto import auto_landmarks

    found = auto_landmarks(model, bundled_render.front)
    truth = bundled_render.landmarks.front.points
    assert set(found.landmarks.front.points) == set(truth)
    err = {n: float(np.hypot(*np.subtract(found.landmarks.front.points[n], truth[n])))
           for n in truth}
    e = np.array(list(err.values()))
    print(f"median {np.median(e):.2f} px, max {e.max():.2f} px")
    # measured: median 1.01 px, max 3.00 px (the neck's outline); the issue asks for 2 and 6
    assert np.median(e) < 2.0 and e.max() < 6.0, err
    assert found.mouth.neutral, found.mouth
    assert found.sources["head_top"] == "silhouette"


def test_the_fitted_points_hold_on_test_renders_of_posed_lit_heads(model):
    """The first 12 TEST renders of scripts/fit_mesh_points.py (deformed, turned up to 6
    degrees, tinted, lit; none of them trained on): the figures its README paragraph gives."""
    _require_runtime()
    import importlib.util

    spec = importlib.util.spec_from_file_location("fit_mesh_points",
                                                  REPO / "scripts" / "fit_mesh_points.py")
    fit = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fit)
    from festvis.individualize.auto import MESH_VERTEX, MeshPoint, mesh_point_table

    seeds = range(10_000, 10_012)
    meshes, truths, _ = fit.collect(model, seeds)
    size = np.array([fit.random_case(np.random.default_rng(s))["size"] for s in seeds])
    e = np.concatenate(list(fit.errors(meshes, truths, mesh_point_table(), size).values()))
    single = {n: MeshPoint((k,), (1.0,)) for n, k in MESH_VERTEX.items()}
    e0 = np.concatenate(list(fit.errors(meshes, truths, single, size).values()))
    print(f"median {np.median(e):.2f} px, 95% {np.percentile(e, 95):.2f} px "
          f"(anatomical {np.median(e0):.2f}, {np.percentile(e0, 95):.2f})")
    # measured on all 80: median 1.04 px, 95% 3.01 px (anatomical vertices 4.24, 8.16)
    assert np.median(e) < 1.5 and np.percentile(e, 95) < 4.0
    assert np.median(e) < 0.5 * np.median(e0)


def test_the_astronaut_smiles_with_an_open_mouth_and_is_neutralized(model, astronaut):
    _require_runtime()
    from festvis.individualize.auto import auto_landmarks

    raw = auto_landmarks(model, astronaut, neutralize=False)
    found = auto_landmarks(model, astronaut)
    assert found.mouth.open and found.mouth.smiling
    assert found.mouth.gap_cm > 0.5
    # the base model was posed to the expression: jaw and lips away from rest
    rest = model.alpha_of("_")
    assert np.abs(found.photo_alpha - rest).max() > 0.3
    # neutralized: the lower lip and the chin come up, the corners come in
    rp, fp = raw.landmarks.front.points, found.landmarks.front.points
    assert fp["lower_lip"][1] < rp["lower_lip"][1] - 3
    assert fp["chin"][1] < rp["chin"][1]
    width = lambda p: p["lip_corner_left"][0] - p["lip_corner_right"][0]  # noqa: E731
    assert width(fp) < width(rp)
    assert any("smiling" in n and "lip texture" in n for n in found.notes)
    assert any("no profile photo" in n for n in found.notes)


def test_the_astronaut_individualizes_from_the_command_line(model, astronaut, tmp_path):
    _require_runtime()
    from PIL import Image

    from festvis.cli import main

    photo = tmp_path / "astronaut.jpg"
    Image.fromarray(astronaut).save(photo, quality=92)
    out, lm = tmp_path / "astronaut.npz", tmp_path / "astronaut.json"
    assert main(["individualize", str(photo), "--auto", "-o", str(out),
                 "--landmarks", str(lm)]) == 0
    new = load_model(out)
    for lab in ("aba", "apa", "ama", "ibi", "ubu"):
        base = measure_alpha(model, model.alpha_of(lab))["lip_aperture_mm"]
        got = measure_alpha(new, new.alpha_of(lab))["lip_aperture_mm"]
        assert got <= base + 0.5, f"{lab}: lips no longer closed ({got:.2f} mm)"
    a = measure_alpha(new, new.alpha_of("a:"))
    rest = measure_alpha(new, new.alpha_of("_"))
    assert a["lip_aperture_mm"] > 5.0 and a["lip_aperture_mm"] > rest["lip_aperture_mm"] + 5
    # built at rest: the rest shape's lips are closed although the photo smiles open-mouthed
    assert rest["lip_aperture_mm"] <= measure_alpha(model, model.alpha_of("_"))[
        "lip_aperture_mm"] + 1.0
    notes = new.metadata["individualized"]["auto_notes"]
    assert any("no profile photo" in n for n in notes)
    doc = json.loads(lm.read_text())
    assert doc["front"]["image"] == "astronaut.jpg" and len(doc["front"]["points"]) == 20


def test_skin_outside_the_face_is_blended_not_smeared(model, astronaut):
    _require_runtime()
    from festvis.individualize.auto import face_area_photo, skin_colour
    from festvis.individualize.facemesh import find_face_mesh

    mesh = find_face_mesh(astronaut)
    out, weight = face_area_photo(astronaut, mesh)
    skin = skin_colour(astronaut, mesh)
    assert 120 < skin[0] < 255 and skin[0] > skin[2]  # a skin tone, redder than blue
    # far outside the face (the corner, the suit): the skin colour; the nose: the photo
    assert np.abs(out[5, 5].astype(float) - skin).max() <= 1
    assert np.abs(out[500, 250].astype(float) - skin).max() <= 1
    y, x = (int(v) for v in mesh.points[4, 1::-1])
    assert np.array_equal(out[y, x], astronaut[y, x]) and weight[y, x] == 1.0
    # the fade is gradual: no jump larger than the band's smoothstep allows
    row = out[int(mesh.points[1, 1]), :, 0].astype(float)
    assert np.abs(np.diff(row[:int(mesh.points[234, 0]) + 3])).max() < 40


def test_profile_points_from_a_plain_silhouette(model, person):
    _require_runtime()
    from festvis.individualize.auto import auto_landmarks

    found = auto_landmarks(model, person.front, person.profile)
    truth = person.landmarks.profile.points
    err = {n: float(np.hypot(*np.subtract(found.landmarks.profile.points[n], truth[n])))
           for n in truth}
    # measured: median 1.41 px, max 2.32 px (the subnasale, which the nose wings hide)
    assert np.median(list(err.values())) < 2.0, err
    assert max(err.values()) < 4.0, err
    assert found.has_profile


def test_a_busy_profile_background_asks_for_annotate(model, person):
    _require_runtime()
    from festvis.errors import InputError
    from festvis.individualize.auto import auto_landmarks

    rng = np.random.default_rng(0)
    busy = rng.integers(0, 256, size=person.profile.shape, dtype=np.uint8)
    with pytest.raises(InputError, match="festvis annotate"):
        auto_landmarks(model, person.front, busy)


def test_auto_beats_the_unchanged_base_head_on_the_synthetic_person(model):
    """RMS against the known 3D person (scripts/individualize_auto.py prints the table)."""
    _require_runtime()
    from festvis.individualize.auto import individualize_auto
    from festvis.individualize.synthetic import make_synthetic_person

    p = make_synthetic_person(model, noise_px=1.0, seed=0)

    def rms(m) -> float:
        return float(np.sqrt(np.mean(np.sum((m.points(m.alpha_of("_")) - p.neutral) ** 2,
                                            -1))) * 10)

    result, found = individualize_auto(model, p.front, p.profile)
    assert found.has_profile
    # measured: 2.40 mm against 4.21 mm for the base head unchanged (frontal photo alone 2.44)
    assert rms(result.model) < 0.7 * rms(model)
    alone, _ = individualize_auto(model, p.front, None)
    assert rms(alone.model) < 0.7 * rms(model)
    # with the known eye distance (the scale a frontal photo cannot give): 0.59 mm, where the
    # landmarks marked with 1 px noise give 1.18 mm
    kd = p.landmarks.known_distance
    scaled, _ = individualize_auto(model, p.front, p.profile, known_distance=kd)
    assert rms(scaled.model) < 1.0


def test_annotate_opens_with_the_automatic_points(model, astronaut, person, tmp_path):
    _require_runtime()
    from PIL import Image

    from festvis.annotate import page_config
    from festvis.commands.annotate import _auto_initial

    front, profile = tmp_path / "front.png", tmp_path / "profile.png"
    Image.fromarray(person.front).save(front)
    Image.fromarray(person.profile).save(profile)
    initial = _auto_initial(model, front, profile, "right")
    cfg = page_config(model, "right", initial)
    assert len(cfg["initial"]["front"]) == 20 and len(cfg["initial"]["profile"]) == 12
    # a profile on a busy background: the frontal points only
    busy = tmp_path / "busy.png"
    Image.fromarray(np.random.default_rng(1).integers(0, 256, (300, 300, 3), dtype=np.uint8)
                    ).save(busy)
    Image.fromarray(astronaut).save(front)
    cfg = page_config(model, "right", _auto_initial(model, front, busy, "right"))
    assert len(cfg["initial"]["front"]) == 20 and cfg["initial"]["profile"] == {}


def test_lip_height_decides_whether_the_lip_texture_can_be_taken(astronaut):
    _require_runtime()
    import dataclasses

    from festvis.individualize.auto import LIP_MIDLINE, MIN_LIP_PX, lip_height_px
    from festvis.individualize.facemesh import find_face_mesh

    mesh = find_face_mesh(astronaut)
    assert lip_height_px(mesh) > 2 * MIN_LIP_PX  # her lips show well
    pts = mesh.points.copy()
    uo, ui, li, lo = LIP_MIDLINE
    pts[uo], pts[lo] = pts[ui], pts[li]  # lips rolled in: no red shows
    assert lip_height_px(dataclasses.replace(mesh, points=pts)) < MIN_LIP_PX


def test_front_and_profile_photo_from_the_command_line(model, person, tmp_path):
    """Both photos, plain background: the profile from its silhouette, cylindrical texture."""
    _require_runtime()
    from PIL import Image

    from festvis.cli import main

    front, profile = tmp_path / "front.png", tmp_path / "profile.png"
    Image.fromarray(person.front).save(front)
    Image.fromarray(person.profile).save(profile)
    out = tmp_path / "p.npz"
    assert main(["individualize", str(front), str(profile), "--auto", "--texture",
                 "cylindrical", "--texture-size", "256x256", "-o", str(out)]) == 0
    new = load_model(out)
    meta = new.metadata["individualized"]
    assert meta["texture"] == "cylindrical"
    assert any("silhouette" in n for n in meta["auto_notes"])
    assert not any("no profile photo" in n for n in meta["auto_notes"])
    rest = new.points(new.alpha_of("_"))
    err = float(np.sqrt(np.mean(np.sum((rest - person.neutral) ** 2, -1))) * 10)
    base = float(np.sqrt(np.mean(np.sum((model.points(model.alpha_of("_"))
                                         - person.neutral) ** 2, -1))) * 10)
    assert err < 0.85 * base, (err, base)
