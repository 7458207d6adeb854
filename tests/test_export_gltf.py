"""``festvis export``: the animated glTF is valid, loads, and moves exactly as festvis's head."""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from festvis.cli import main
from festvis.curves import compute_curves
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read

DATA = Path(__file__).parent / "data"
VALIDATE_JS = Path(__file__).parent / "tools" / "gltf_validate.mjs"
SENTENCES = ["guten_tag_wie_geht_es_ihnen.pho", "lampe.pho", "strumpf.pho"]


def validator_report(path: Path) -> dict:
    """The Khronos glTF validator's report on ``path`` (skip, or fail under CI, without it)."""
    node = shutil.which("node")
    message = None
    if node is None:
        message = "node is not installed: the Khronos glTF validator runs on Node.js"
    else:
        probe = subprocess.run([node, "-e", "require('gltf-validator')"], capture_output=True,
                               env={**os.environ, "NODE_PATH": _node_path()}, timeout=60)
        if probe.returncode != 0:
            message = ("the npm package gltf-validator is not installed (set "
                       "FESTVIS_GLTF_VALIDATOR to the node_modules folder it is in)")
    if message is not None:
        if os.environ.get("FESTVIS_REQUIRE_TOOLS"):
            pytest.fail(message + " (FESTVIS_REQUIRE_TOOLS is set)")
        pytest.skip(message)
    done = subprocess.run([node, str(VALIDATE_JS), str(path)], capture_output=True, text=True,
                          timeout=120, check=True)
    return json.loads(done.stdout)


def _node_path() -> str:
    where = os.environ.get("FESTVIS_GLTF_VALIDATOR", "")
    return os.pathsep.join(p for p in (where, os.environ.get("NODE_PATH", "")) if p)


def read_glb(path: Path) -> tuple[dict, bytes]:
    """JSON and BIN chunks of a GLB, read here without festvis's own reader."""
    data = path.read_bytes()
    magic, version, total = struct.unpack_from("<4sII", data)
    assert (magic, version, total) == (b"glTF", 2, len(data))
    jlen, jtype = struct.unpack_from("<I4s", data, 12)
    assert jtype == b"JSON"
    blen, btype = struct.unpack_from("<I4s", data, 20 + jlen)
    assert btype == b"BIN\0"
    return json.loads(data[20:20 + jlen]), data[28 + jlen:28 + jlen + blen]


def accessor(doc: dict, binary: bytes, i: int) -> np.ndarray:
    acc = doc["accessors"][i]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[acc["type"]]
    arr = np.frombuffer(binary, dtype=dtype, count=acc["count"] * width,
                        offset=view.get("byteOffset", 0) + acc.get("byteOffset", 0))
    return arr.reshape(acc["count"], width) if width > 1 else arr


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    """Each test sentence exported as .glb (two models) and one as .gltf."""
    out = tmp_path_factory.mktemp("export")
    files = {}
    for name in SENTENCES:
        target = out / (Path(name).stem + ".glb")
        assert main(["-q", "export", str(DATA / name), "-o", str(target),
                     "--coarticulation", "cohen-massaro,spline"]) == 0
        files[name] = target
    gltf = out / "lampe_text.gltf"
    assert main(["-q", "export", str(DATA / "lampe.pho"), "-o", str(gltf)]) == 0
    files["gltf"] = gltf
    return files


def test_validator_reports_no_errors(exports):
    for path in exports.values():
        report = validator_report(path)
        issues = report["issues"]
        assert issues["numErrors"] == 0, (path.name, issues["messages"])
        assert issues["numWarnings"] == 0, (path.name, issues["messages"])
        assert report["info"]["hasMorphTargets"] and report["info"]["hasTextures"]
        assert report["info"]["animationCount"] == (1 if path.suffix == ".gltf" else 2)


def test_validator_catches_a_broken_file(exports, tmp_path):
    # the check above could fail: a file whose index points past the vertices is an error
    doc, binary = read_glb(exports["lampe.pho"])
    doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]]["count"] += 3
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    bad = tmp_path / "bad.glb"
    bad.write_bytes(struct.pack("<4sII", b"glTF", 2, 28 + len(text) + len(binary))
                    + struct.pack("<I4s", len(text), b"JSON") + text
                    + struct.pack("<I4s", len(binary), b"BIN\0") + binary)
    assert validator_report(bad)["issues"]["numErrors"] > 0


def test_morph_weights_reproduce_render_vertices(exports):
    """The glb's base + weighted targets at 20 frames vs festvis's render_vertices: <= 0.1 mm."""
    model = load_model()
    utt = canonicalize(read(str(DATA / SENTENCES[0])))
    curves = compute_curves(utt, model, coarticulation="spline", fps=25.0)
    doc, binary = read_glb(exports[SENTENCES[0]])
    prim = doc["meshes"][0]["primitives"][0]
    base = accessor(doc, binary, prim["attributes"]["POSITION"]).astype(np.float64)
    targets = np.stack([accessor(doc, binary, t["POSITION"]) for t in prim["targets"]])
    # the six parameters, then the tongue channels (weights in mm) of the bundled head's rig
    assert doc["meshes"][0]["extras"]["targetNames"] == [*model.PARAMS,
                                                        *model.tongue_rig.channels]
    anim = next(a for a in doc["animations"] if a["name"] == "spline")
    sampler = anim["samplers"][anim["channels"][0]["sampler"]]
    assert anim["channels"][0]["target"]["path"] == "weights"
    assert sampler["interpolation"] == "LINEAR"
    key_times = accessor(doc, binary, sampler["input"]).astype(np.float64)
    key_weights = accessor(doc, binary, sampler["output"]).reshape(len(key_times), -1)
    assert len(key_times) == curves.n_frames
    frames = np.linspace(0, curves.n_frames - 1, 20).round().astype(int)
    worst = 0.0
    for k in frames:
        t = k / curves.fps
        # sample the animation as a viewer does: linear between the two keys around t
        w = np.array([np.interp(t, key_times, key_weights[:, c])
                      for c in range(key_weights.shape[1])])
        gltf_mm = (base + np.tensordot(w, targets, axes=(0, 0))) * 1000.0
        festvis_mm = model.render_vertices(curves.channels(model)[k]) * 10.0
        worst = max(worst, float(np.linalg.norm(gltf_mm - festvis_mm, axis=1).max()))
    assert worst <= 0.1, worst  # the largest vertex distance, mm
    # and the frames do move: a wrong weight would be seen (the jaw opens by millimetres)
    spread = np.ptp(model.render_vertices(curves.alpha[frames]) * 10.0, axis=0).max()
    assert spread > 5.0


def test_loads_in_trimesh(exports):
    import trimesh

    model = load_model()
    for key in (SENTENCES[0], "gltf"):
        scene = trimesh.load(exports[key], process=False)
        (geom,) = scene.geometry.values()
        assert geom.vertices.shape == (model.n_vertices, 3)
        assert len(geom.faces) == len(model.faces)
        np.testing.assert_allclose(geom.vertices, model.render_mean * 0.01, atol=1e-6)
        assert geom.visual.material.baseColorTexture.size == model.texture.shape[1::-1]


def test_audio_and_timing_beside(exports, tmp_path):
    from festvis.tts import mbrola

    # the input's recording goes beside the glb with the same stem; the extras name it
    src = tmp_path / "in"
    src.mkdir()
    (src / "lampe.pho").write_bytes((DATA / "lampe.pho").read_bytes())
    wav = b"RIFF" + b"\0" * 40
    (tmp_path / "rec.wav").write_bytes(wav)
    out = tmp_path / "out" / "talk.glb"
    assert main(["-q", "export", str(src / "lampe.pho"), "--audio", str(tmp_path / "rec.wav"),
                 "-o", str(out)]) == 0
    assert (out.parent / "talk.wav").read_bytes() == wav
    extras = read_glb(out)[0]["extras"]["festvis"]
    assert extras["audio"]["uri"] == "talk.wav" and extras["audio"]["start_s"] == 0.0
    assert extras["fps"] == 25.0
    assert extras["n_frames"] == round(extras["duration_s"] * 25)
    assert extras["segments"][0]["start"] == 0.0
    # MBROLA's wave, as render --mbrola
    if shutil.which("mbrola") is None and not os.environ.get("FESTVIS_REQUIRE_TOOLS"):
        pytest.skip("mbrola is not installed")
    out2 = tmp_path / "m.gltf"
    assert main(["-q", "export", str(DATA / "lampe.pho"), "--mbrola", "de1", "-o", str(out2)]) == 0
    expect = mbrola.synthesize(DATA / "lampe.pho", "de1", tmp_path / "expect.wav")
    assert (tmp_path / "m.wav").read_bytes() == expect.read_bytes()
    assert (tmp_path / "m.bin").stat().st_size > 0
    assert json.loads(out2.read_text())["extras"]["festvis"]["audio"]["uri"] == "m.wav"


def test_bad_requests_are_one_line_errors(tmp_path, capsys):
    assert main(["export", str(DATA / "lampe.pho"), "-o", str(tmp_path / "x.fbx")]) == 2
    assert "as .glb or .gltf" in capsys.readouterr().err
    assert main(["export", str(DATA / "lampe.pho"), "--coarticulation", "spline,,x",
                 "-o", str(tmp_path / "x.glb")]) == 2
    assert main(["export", str(DATA / "lampe.pho"), "--coarticulation", "no-such-model",
                 "-o", str(tmp_path / "x.glb")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_companions_are_not_replaced_without_force(tmp_path, capsys):
    out = tmp_path / "talk.gltf"
    (tmp_path / "talk.bin").write_bytes(b"mine")
    assert main(["export", str(DATA / "lampe.pho"), "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "talk.bin").read_bytes() == b"mine" and not out.exists()
    assert main(["-q", "export", str(DATA / "lampe.pho"), "-o", str(out), "--force"]) == 0
    assert (tmp_path / "talk.bin").stat().st_size > 1000
    # the recording beside the input, exported beside itself: kept as it is, not refused
    (tmp_path / "talk.pho").write_bytes((DATA / "lampe.pho").read_bytes())
    (tmp_path / "talk.wav").write_bytes(b"RIFF" + b"\0" * 40)
    assert main(["-q", "export", str(tmp_path / "talk.pho"), "-o", str(tmp_path / "talk.glb")]) == 0
    doc, _ = read_glb(tmp_path / "talk.glb")
    assert doc["extras"]["festvis"]["audio"]["uri"] == "talk.wav"
    assert (tmp_path / "talk.wav").read_bytes() == b"RIFF" + b"\0" * 40


def test_fewer_keys_within_the_stated_bound(tmp_path):
    """--max-error 1: fewer keys, and every video frame within 1 mm of render_vertices (the
    tongue tip moves by millimetres a frame, so 0.5 mm keeps nearly every frame)."""
    model = load_model()
    name = "guten_tag_wie_geht_es_ihnen.pho"
    out = tmp_path / "sparse.glb"
    assert main(["-q", "export", str(DATA / name), "--coarticulation", "spline",
                 "--max-error", "1", "-o", str(out)]) == 0
    doc, binary = read_glb(out)
    sampler = doc["animations"][0]["samplers"][0]
    key_times = accessor(doc, binary, sampler["input"]).astype(np.float64)
    key_weights = accessor(doc, binary, sampler["output"]).reshape(len(key_times), -1)
    curves = compute_curves(canonicalize(read(str(DATA / name))), model, coarticulation="spline")
    assert 2 <= len(key_times) < curves.n_frames
    prim = doc["meshes"][0]["primitives"][0]
    base = accessor(doc, binary, prim["attributes"]["POSITION"]).astype(np.float64)
    targets = np.stack([accessor(doc, binary, t["POSITION"]) for t in prim["targets"]])
    worst = 0.0
    for k in range(curves.n_frames):  # every frame, not only the kept ones
        w = np.array([np.interp(k / curves.fps, key_times, key_weights[:, c])
                      for c in range(key_weights.shape[1])])
        mm = (base + np.tensordot(w, targets, axes=(0, 0))) * 1000.0
        worst = max(worst, float(np.abs(mm - model.render_vertices(curves.channels(model)[k]) * 10)
                                         .max()))
    assert worst <= 1.0 + 1e-3, worst
    info = doc["extras"]["festvis"]["animations"][0]
    assert info["keys"] == len(key_times) and info["max_error_mm"] <= 1.0
    assert worst <= info["max_error_mm"] + 1e-3  # the file states a distance; this is per axis
    # a tighter bound needs more keys
    tight = tmp_path / "tight.glb"
    assert main(["-q", "export", str(DATA / name), "--coarticulation", "spline",
                 "--max-error", "0.1", "-o", str(tight)]) == 0
    assert read_glb(tight)[0]["extras"]["festvis"]["animations"][0]["keys"] > len(key_times)
    assert main(["export", str(DATA / name), "--max-error", "0",
                 "-o", str(tmp_path / "z.glb")]) == 2


def test_piped_pho_spoken_by_mbrola(tmp_path):
    import sys

    from conftest import require_tool

    from festvis.tts import mbrola

    require_tool("mbrola", "export --mbrola runs MBROLA")
    out = tmp_path / "piped.glb"
    done = subprocess.run([sys.executable, "-m", "festvis", "-q", "export", "-", "--mbrola",
                           "de1", "-o", str(out)], input=(DATA / "lampe.pho").read_bytes(),
                          capture_output=True, timeout=300)
    assert done.returncode == 0, done.stderr
    expect = mbrola.synthesize(DATA / "lampe.pho", "de1", tmp_path / "expect.wav")
    assert (tmp_path / "piped.wav").read_bytes() == expect.read_bytes()
    assert read_glb(out)[0]["extras"]["festvis"]["audio"]["uri"] == "piped.wav"


def test_same_input_same_bytes(tmp_path):
    for name in ("a.glb", "b.glb"):
        assert main(["-q", "export", str(DATA / "mama.pho"), "-o", str(tmp_path / name)]) == 0
    assert (tmp_path / "a.glb").read_bytes() == (tmp_path / "b.glb").read_bytes()
