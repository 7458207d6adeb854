"""The corpus import format, `festvis build-model`, `model info` and `model export`."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import trimesh

from festvis.cli import main
from festvis.errors import InputError, ModelError
from festvis.model import load_model
from festvis.model.corpus import Corpus
from festvis.model.corpus_io import read_corpus, write_corpus

POINTS = [f"p{i:02d}" for i in range(12)]
GROUPS = {"jaw": POINTS[0:4], "lips": POINTS[4:9], "larynx": POINTS[9:12],
          "lower_lip": POINTS[6:9]}
LANDMARKS = {"nose_root": "p00", "upper_incisor": "p01", "lower_incisor": "p02",
             "lip_upper_inner_mid": "p04", "lip_lower_inner_mid": "p05",
             "lip_upper_outer_mid": "p06", "lip_lower_outer_mid": "p07",
             "lip_corner_left": "p08", "lip_corner_right": "p03"}


def _small_corpus(n: int = 20, seed: int = 4) -> Corpus:
    rng = np.random.default_rng(seed)
    mean = rng.normal(size=(12, 3))
    basis = rng.normal(size=(6, 12, 3)) * 0.2
    data = mean + np.tensordot(rng.normal(size=(n, 6)), basis, axes=(1, 0))
    idx = {n_: i for i, n_ in enumerate(POINTS)}
    return Corpus(labels=tuple(["_"] + [f"v{i}" for i in range(n - 1)]),
                  point_names=tuple(POINTS), data=data,
                  groups={g: np.array(sorted(idx[m] for m in ms)) for g, ms in GROUPS.items()},
                  landmarks={k: idx[v] for k, v in LANDMARKS.items()},
                  metadata={"name": "small", "source": "random factors", "synthetic": True})


@pytest.fixture()
def corpus_dir(tmp_path):
    write_corpus(_small_corpus(), tmp_path / "corpus")
    return tmp_path / "corpus"


def test_write_then_read_gives_the_same_corpus(corpus_dir):
    c0 = _small_corpus()
    c = read_corpus(corpus_dir)
    assert c.labels == c0.labels and c.point_names == c0.point_names
    np.testing.assert_allclose(c.data, c0.data, atol=1e-6)
    assert {k: list(v) for k, v in c.groups.items()} == {k: list(v) for k, v in c0.groups.items()}
    assert c.landmarks == c0.landmarks
    assert c.metadata["source"] == "random factors" and c.metadata["synthetic"] is True
    # the corpus.toml itself may be named instead of the directory
    assert read_corpus(corpus_dir / "corpus.toml").labels == c0.labels


def test_millimetres_are_converted(corpus_dir):
    toml = corpus_dir / "corpus.toml"
    toml.write_text(toml.read_text().replace('units = "cm"', 'units = "mm"'))
    np.testing.assert_allclose(read_corpus(corpus_dir).data, _small_corpus().data / 10,
                               atol=1e-6)


def _edit(path, old, new, count=1):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, count))


@pytest.mark.parametrize("file, old, new, message, line", [
    ("visemes.csv", "_,p03,", "_,nosuch,", "unknown point 'nosuch'", 5),
    ("visemes.csv", "_,p01,", "_,p00,", "gives point 'p00' twice", 3),
    ("points.csv", "p11\n", "p10\n", "listed twice", 13),
    ("visemes.csv", "viseme,point,x,y,z", "label,point,x,y,z", "header must name", 1),
])
def test_malformed_csv_names_file_and_line(corpus_dir, file, old, new, message, line):
    _edit(corpus_dir / file, old, new)
    with pytest.raises(InputError, match=message) as info:
        read_corpus(corpus_dir)
    assert info.value.file.endswith(file) and info.value.line == line


def test_non_numeric_coordinate(corpus_dir):
    vis = corpus_dir / "visemes.csv"
    lines = vis.read_text().splitlines()
    parts = lines[6].split(",")
    parts[3] = "abc"
    lines[6] = ",".join(parts)
    vis.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="y 'abc' is not a number") as info:
        read_corpus(corpus_dir)
    assert info.value.line == 7


def test_missing_point_in_a_viseme(corpus_dir):
    vis = corpus_dir / "visemes.csv"
    vis.write_text("\n".join(ln for ln in vis.read_text().splitlines()
                             if not ln.startswith("v3,p07,")) + "\n")
    with pytest.raises(InputError, match="viseme 'v3' lacks point"):
        read_corpus(corpus_dir)


@pytest.mark.parametrize("old, new, error, message", [
    ('format = "festvis-corpus"', 'format = "other"', InputError, "not a festvis corpus"),
    ("version = 1", "version = 7", InputError, "version 7 is not supported"),
    ('units = "cm"', 'units = "inch"', InputError, "units must be"),
    ('"jaw" = [', '"jaw" = [ "ghost", ', InputError, "group 'jaw' names unknown point 'ghost'"),
    ('jaw1 = "jaw"', 'jaw1 = "chin"', ModelError, "guided by group 'chin'"),
    ('"nose_root" = "p00"', '"nose_root" = "p99"', InputError, "landmark 'nose_root'"),
    ("[groups]", "[groups", InputError, "invalid TOML"),
])
def test_bad_corpus_toml(corpus_dir, old, new, error, message):
    _edit(corpus_dir / "corpus.toml", old, new)
    with pytest.raises(error, match=message) as info:
        read_corpus(corpus_dir)
    assert info.value.file.endswith("corpus.toml")
    assert info.value.line is not None


def test_no_corpus_there(tmp_path):
    with pytest.raises(InputError, match="no such corpus"):
        read_corpus(tmp_path / "nothing")


def test_build_model_cli_builds_a_loadable_model(corpus_dir, tmp_path, capsys):
    out = tmp_path / "m.npz"
    report = tmp_path / "r.json"
    assert main(["build-model", str(corpus_dir), "-o", str(out), "--report", str(report)]) == 0
    printed = capsys.readouterr().out
    assert "variance explained" in printed and "total 100.0%" in printed
    m = load_model(out)
    assert m.viseme_labels == _small_corpus().labels
    assert m.metadata["source"] == "random factors"
    assert m.metadata["render_mesh"].startswith("automatic Delaunay")
    assert len(m.faces) > 0 and m.n_vertices == 12
    np.testing.assert_allclose(m.points(m.viseme_alpha), _small_corpus().data, atol=1e-5)
    rep = json.loads(report.read_text())
    assert set(rep["correlations"]) == set(m.PARAMS)
    assert rep["variance_explained_total"] == pytest.approx(1.0, abs=1e-6)
    # same corpus, same bytes
    out2 = tmp_path / "m2.npz"
    assert main(["-q", "build-model", str(corpus_dir), "-o", str(out2)]) == 0
    assert out.read_bytes() == out2.read_bytes()


def test_build_model_cli_error_is_one_line_and_writes_nothing(corpus_dir, tmp_path, capsys):
    _edit(corpus_dir / "visemes.csv", "_,p03,", "_,nosuch,")
    out = tmp_path / "m.npz"
    assert main(["build-model", str(corpus_dir), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "visemes.csv:5: unknown point 'nosuch'" in err and "\n" not in err
    assert not out.exists()


@pytest.mark.parametrize("make, message", [
    # Regressions: -o m.xyz wrote a model under any name; a report that could not be
    # written left the model written beside nothing.
    (lambda d: ["-o", str(d / "m.xyz")], r"m\.xyz: a model file is written as \.npz"),
    (lambda d: ["-o", str(d / "m.npz"), "--report", str(d / "r.txt")],
     r"r\.txt: the report is written as a \.json"),
    (lambda d: ["-o", str(d / "m.npz"), "--report", str(d / "taken.json")],
     r"taken\.json: cannot write: is a directory"),
])
def test_build_model_output_errors_leave_nothing(corpus_dir, tmp_path, capsys, make, message):
    out_dir = tmp_path / "out"
    (out_dir / "taken.json").mkdir(parents=True)
    assert main(["build-model", str(corpus_dir), *make(out_dir)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert [p.name for p in out_dir.iterdir()] == ["taken.json"]


def test_the_exported_generic_corpus_rebuilds_the_bundled_model(tmp_path):
    from festvis.model.generic.head import generic_corpus

    corpus, _ = generic_corpus()
    write_corpus(corpus, tmp_path / "generic")
    assert main(["-q", "build-model", str(tmp_path / "generic"), "-o",
                 str(tmp_path / "g.npz")]) == 0
    rebuilt, bundled = load_model(tmp_path / "g.npz"), load_model()
    np.testing.assert_allclose(rebuilt.basis, bundled.basis, atol=1e-4)
    np.testing.assert_allclose(rebuilt.viseme_alpha, bundled.viseme_alpha, atol=1e-4)
    assert rebuilt.synthetic and rebuilt.landmarks == bundled.landmarks


def test_model_info_cli(capsys):
    assert main(["model", "info"]) == 0
    out = capsys.readouterr().out
    assert "synthetic:  yes" in out and "jaw1" in out and "lar1" in out
    assert "correlation of each parameter" in out and "98" in out
    assert "synthetic generator's gestures" in out and "jaw_deg" in out
    assert main(["model", "info", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["synthetic"] is True and len(rep["rms_error_mm"]) == 98
    assert main(["model", "info", "--visemes"]) == 0
    assert "\na:\t" in capsys.readouterr().out


@pytest.mark.parametrize("ext", [".obj", ".ply", ".glb"])
def test_model_export_writes_a_mesh_trimesh_reads_back(tmp_path, ext):
    out = tmp_path / f"head{ext}"
    assert main(["-q", "model", "export", "--viseme", "a:", "-o", str(out)]) == 0
    mesh = trimesh.load(out, force="mesh", process=False)
    m = load_model()
    assert len(mesh.faces) == len(m.faces)
    if ext != ".obj":  # OBJ readers may merge/split vertices at texture seams
        np.testing.assert_allclose(mesh.vertices, m.render_vertices(m.alpha_of("a:")),
                                   atol=1e-4)
    else:
        assert (tmp_path / "head.mtl").exists() and (tmp_path / "head.png").exists()
        lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
        ref = m.render_vertices(m.alpha_of("a:"))
        np.testing.assert_allclose(lo, ref.min(axis=0), atol=1e-4)
        np.testing.assert_allclose(hi, ref.max(axis=0), atol=1e-4)


def test_model_export_errors(tmp_path, capsys):
    assert main(["model", "export", "--viseme", "zz", "-o", str(tmp_path / "x.ply")]) == 2
    assert "no viseme 'zz'" in capsys.readouterr().err
    assert main(["model", "export", "-o", str(tmp_path / "x.stl")]) == 2
    assert "use one of .obj, .ply, .glb" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_optional_triangles_and_texture_are_used(corpus_dir, tmp_path):
    from PIL import Image

    (corpus_dir / "triangles.csv").write_text("a,b,c\n# two triangles\np00,p01,p02\np02,p03,p04\n")
    pts = corpus_dir / "points.csv"
    pts.write_text("name,u,v\n" + "".join(f"{n},{i / 11:.3f},0.5\n" for i, n in enumerate(POINTS)))
    Image.fromarray(np.full((4, 8, 3), 200, np.uint8)).save(corpus_dir / "skin.png")
    toml = corpus_dir / "corpus.toml"
    _edit(toml, 'visemes = "visemes.csv"',
          'visemes = "visemes.csv"\ntriangles = "triangles.csv"\ntexture = "skin.png"')
    c = read_corpus(corpus_dir)
    assert c.triangles.tolist() == [[0, 1, 2], [2, 3, 4]]
    assert c.texture.shape == (4, 8, 3) and c.uv.shape == (12, 2)
    out = tmp_path / "m.npz"
    assert main(["-q", "build-model", str(corpus_dir), "-o", str(out)]) == 0
    m = load_model(out)
    assert m.faces.tolist() == [[0, 1, 2], [2, 3, 4]] and m.texture.shape == (4, 8, 3)
    assert m.metadata["render_mesh"] == "corpus triangulation"
    # a triangle naming an unknown point is reported with its line
    (corpus_dir / "triangles.csv").write_text("a,b,c\np00,p01,p02\np02,p03,zz\n")
    with pytest.raises(InputError, match="unknown point 'zz'") as info:
        read_corpus(corpus_dir)
    assert info.value.line == 3


def test_a_model_without_landmarks_still_gets_info(corpus_dir, tmp_path, capsys):
    toml = corpus_dir / "corpus.toml"
    text = toml.read_text()
    toml.write_text(text[: text.index("[landmarks]")])
    out = tmp_path / "m.npz"
    assert main(["build-model", str(corpus_dir), "-o", str(out)]) == 0
    assert "measures are unavailable" in capsys.readouterr().out
    assert main(["model", "info", str(out)]) == 0
    assert "measures: unavailable" in capsys.readouterr().out
