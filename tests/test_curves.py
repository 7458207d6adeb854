"""Curves from real segment files through the generic head (festvis.curves, commands)."""

from __future__ import annotations

import csv
import io
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import require_tool

from festvis.cli import main
from festvis.coarticulation import available_models, get_model
from festvis.curves import (
    compute_curves,
    corpus_ranges,
    excursions,
    viseme_textgrid,
    write_curves,
    write_textgrid,
)
from festvis.model import load_model, measure_alpha
from festvis.phonesets import canonicalize
from festvis.readers import read
from festvis.visemes import select_targets

DATA = Path(__file__).parent / "data"
RUNNING = ["mama.pho", "oma.pho", "abend.pho", "lampe.pho", "guten_tag_wie_geht_es_ihnen.pho"]
#: p, b, m in each (the last has none: its labial is the /v/ of "wie", see the f/v test)
N_BILABIALS = {"mama.pho": 2, "oma.pho": 1, "abend.pho": 1, "lampe.pho": 2,
               "guten_tag_wie_geht_es_ihnen.pho": 0}
BILABIALS = {"p", "b", "m"}
PARAMS = ("jaw1", "lips1", "lips2", "lips3", "jaw2", "lar1")
BUILTIN = ["spline", "linear", "pchip", "cohen-massaro", "cosi", "ohman"]


@pytest.fixture(scope="module")
def model():
    return load_model()


def load(name: str):
    return canonicalize(read(DATA / name))


def dense(utt, model, coarticulation, vmap="default", fps=100.0, step=0.001):
    """The trajectory at 1 ms steps (continuous time), with its measures."""
    targets = select_targets(utt, vmap, fps, model)
    t = np.arange(0.0, utt.duration + step / 2, step)
    alpha = get_model(coarticulation).trajectory(utt.segments, targets, t)
    return t, alpha, measure_alpha(model, alpha)


# --------------------------------------------------------------------------- basics


def test_curves_have_one_row_per_frame(model):
    utt = load("guten_tag_paper.pho")
    for fps in (25.0, 100.0, 29.97):
        c = compute_curves(utt, model, viseme_map="paper", coarticulation="spline", fps=fps)
        assert c.n_frames == max(1, round(utt.duration * fps))
        assert np.allclose(c.times, np.arange(c.n_frames) / fps)
        assert c.alpha.shape == (c.n_frames, 6) and np.all(np.isfinite(c.alpha))
        assert c.viseme_map == "paper" and c.coarticulation == "spline"


def test_default_curves_do_not_depend_on_the_frame_rate(model):
    # the default map places key frames at exact times: 25 fps frames are every 4th at 100 fps
    utt = load("guten_tag_wie_geht_es_ihnen.pho")
    for coart in ("cohen-massaro", "cosi", "ohman", "linear", "pchip"):
        a = compute_curves(utt, model, coarticulation=coart, fps=25.0).alpha
        b = compute_curves(utt, model, coarticulation=coart, fps=100.0).alpha
        n = min(len(a), len(b[::4]))
        assert np.allclose(a[:n], b[::4][:n], atol=1e-9), coart


def test_paper_spline_curves_hit_the_corpus_visemes_at_the_key_frames(model):
    utt = load("guten_tag_paper.pho")
    # the paper's method itself: the spline through the key frames, without the
    # post-steps (kinematic limits and rounding lead, which may pull a key frame
    # off its viseme)
    c = compute_curves(utt, model, viseme_map="paper", coarticulation="spline", fps=25.0,
                       kinematics=None, rounding_lead=None)
    for t in c.targets:
        expected = model.alpha_of(t.viseme)
        for k in range(t.frames[0], t.frames[1] + 1):
            assert np.allclose(c.alpha[k], expected, atol=1e-12), (t.label, k)
    # the rest position is the model's neutral viseme
    assert np.allclose(c.alpha[0], model.alpha_of("_"))


def test_every_model_gives_curves_for_the_running_utterances(model):
    for name in RUNNING:
        utt = load(name)
        for coart in BUILTIN:
            c = compute_curves(utt, model, coarticulation=coart, fps=25.0)
            assert np.all(np.isfinite(c.alpha)), (name, coart)
            meas = c.measures()
            assert all(np.all(np.isfinite(v)) for v in meas.values())


# --------------------------------------------------------------------------- lips close


@pytest.mark.parametrize("coarticulation", ["cohen-massaro", "spline", "cosi", "ohman"])
@pytest.mark.parametrize("name", RUNNING)
def test_lips_close_during_every_bilabial(model, name, coarticulation):
    """Aperture <= 1 mm at some time within every p, b, m (and at a 100 fps frame)."""
    utt = load(name)
    t, _, meas = dense(utt, model, coarticulation)
    aperture = meas["lip_aperture_mm"]
    frames = np.arange(round(utt.duration * 100)) / 100
    c = compute_curves(utt, model, coarticulation=coarticulation, fps=100.0)
    frame_ap = c.measures()["lip_aperture_mm"]
    found = 0
    for seg in utt.segments:
        if seg.phone not in BILABIALS:
            continue
        found += 1
        inside = (t >= seg.start) & (t <= seg.end)
        assert aperture[inside].min() <= 1.0, (seg, aperture[inside].min())
        in_frames = (frames >= seg.start) & (frames < seg.end)
        assert frame_ap[in_frames].min() <= 1.0, (seg, frame_ap[in_frames].min())
    assert found == N_BILABIALS[name]


def test_lips_are_open_on_the_open_vowels(model):
    # the closure test would pass for a mouth that never opens: check that it opens
    utt = load("mama.pho")
    t, _, meas = dense(utt, model, "cohen-massaro")
    vowels = [seg for seg in utt.segments if seg.phone == "a"]
    assert len(vowels) == 2  # Ma-ma
    for seg in vowels:
        inside = (t >= seg.start) & (t <= seg.end)
        assert inside.any() and meas["lip_aperture_mm"][inside].max() > 5.0


# --------------------------------------------------------------------------- overshoot


def test_shape_preserving_models_stay_in_the_corpus_range_and_spline_overshoot_is_reported(
        model):
    ranges = corpus_ranges(model)
    spline_excess = []
    for name in RUNNING:
        utt = load(name)
        for coart in ("pchip", "linear", "cohen-massaro", "cosi", "ohman"):
            # the interpolation itself: the kinematic limits, which act on the
            # measures in mm, may move a parameter a little beyond the corpus range
            c = compute_curves(utt, model, coarticulation=coart, fps=100.0, kinematics=None,
                               rounding_lead=None)
            params = [e for e in excursions(c) if e.quantity in PARAMS]
            assert params == [], (name, coart)
        for vmap in ("default", "paper"):
            c = compute_curves(utt, model, viseme_map=vmap, coarticulation="spline", fps=100.0)
            spline_excess += excursions(c)
    # the spline leaves the range of the corpus visemes somewhere in these utterances
    assert spline_excess
    for e in spline_excess:
        assert e.excess > 0 and e.start <= e.peak_time <= e.end
        assert (e.low, e.high) == ranges[e.quantity]


# --------------------------------------------------------------------------- rounding


def rise_onset(t, protrusion, start, vowel, fraction=0.1):
    """First time after ``start`` where protrusion exceeds rest + fraction of its rise."""
    base = protrusion[np.searchsorted(t, start)]
    inside = (t >= vowel.start) & (t <= vowel.end)
    peak = protrusion[inside].max()
    assert peak > base + 1.0  # the rounded vowel protrudes the lips by more than 1 mm
    level = base + fraction * (peak - base)
    after = np.flatnonzero((t >= start) & (protrusion > level))
    return float(t[after[0]])


@pytest.mark.parametrize("name, vowel_phone", [("stuhl.pho", "u:"), ("strumpf.pho", "U")])
def test_anticipatory_rounding(model, name, vowel_phone):
    """Under cohen-massaro the protrusion starts rising before the rounded vowel's onset."""
    utt = load(name)
    t, _, meas = dense(utt, model, "cohen-massaro")
    vowel = next(s for s in utt.segments if s.phone == vowel_phone)
    start = utt.segments[0].start  # the initial pause: rest
    onset = rise_onset(t, meas["lip_protrusion_mm"], start, vowel)
    assert onset < vowel.start
    # and by more than a frame at 25 fps
    assert vowel.start - onset > 0.04


# --------------------------------------------------------------------------- writers


def test_csv_and_json_writers(model, tmp_path):
    utt = load("guten_tag_paper.pho")
    c = compute_curves(utt, model, viseme_map="paper", coarticulation="cohen-massaro")
    out = write_curves(c, tmp_path / "c.csv")
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert len(rows) == 55
    assert list(rows[0])[:9] == ["frame", "time", "phone", "jaw1", "lips1", "lips2", "lips3",
                                 "jaw2", "lar1"]
    assert {"lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm", "jaw_opening_mm"} <= set(
        rows[0])
    assert [r["phone"] for r in rows][11:13] == ["g", "g"]
    assert np.allclose([float(r["lips1"]) for r in rows], c.alpha[:, 1], atol=1e-6)
    meas = c.measures()
    assert np.allclose([float(r["lip_aperture_mm"]) for r in rows], meas["lip_aperture_mm"],
                       atol=1e-4)
    doc = json.loads(write_curves(c, tmp_path / "c.json").read_text())
    assert doc["n_frames"] == 55 and doc["fps"] == 25.0
    assert doc["coarticulation"]["name"] == "cohen-massaro"
    assert len(doc["alpha"]) == 55 and len(doc["measures"]["lip_width_mm"]) == 55
    assert [k["label"] for k in doc["keyframes"]][:3] == ["_", "/ugu/", "u:"]
    # deterministic: byte-identical
    first = (tmp_path / "c.csv").read_bytes()
    write_curves(compute_curves(utt, model, viseme_map="paper"), tmp_path / "c.csv")
    assert (tmp_path / "c.csv").read_bytes() == first


def test_textgrid_of_the_visemes(model, tmp_path):
    from praatio import textgrid

    utt = load("guten_tag_paper.pho")
    c = compute_curves(utt, model, viseme_map="paper", coarticulation="spline")
    path = write_textgrid(c, tmp_path / "v.TextGrid")
    tg = textgrid.openTextgrid(str(path), includeEmptyIntervals=True)
    assert list(tg.tierNames) == ["phones", "visemes", "keyframes"]
    visemes = [e.label for e in tg.getTier("visemes").entries]
    assert visemes == ["_", "/ugu/", "u:", "/utu/ /iti/", "@", "/9n9/", "/ata/", "a:", "/aka/",
                       "_"]
    points = tg.getTier("keyframes").entries
    assert points[0].time == 0.0 and points[0].label == "_"
    assert any(p.label == "/iti/" and abs(p.time - 0.84) < 1e-9 for p in points)
    assert viseme_textgrid(c).maxTimestamp == pytest.approx(2.2)


def test_praat_reads_the_textgrid(model, tmp_path):
    praat = require_tool("praat", "to check that Praat opens the viseme TextGrid")
    utt = load("guten_tag_paper.pho")
    c = compute_curves(utt, model, viseme_map="paper")
    path = write_textgrid(c, tmp_path / "v.TextGrid")
    script = tmp_path / "check.praat"
    script.write_text(f'tg = Read from file: "{path}"\n'
                      'n = Get number of tiers\nk = Get number of points: 3\n'
                      'i = Get number of intervals: 2\nwriteInfoLine: n, " ", i, " ", k\n')
    res = subprocess.run([praat, "--run", str(script)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    n, i, k = (int(x) for x in res.stdout.split())
    assert (n, i) == (3, 10) and k >= 11


# --------------------------------------------------------------------------- commands


def test_keyframes_command_prints_the_papers_table(capsys):
    assert main(["keyframes", str(DATA / "guten_tag_paper.pho"), "--map", "paper",
                 "--first-frame", "1"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if not ln.startswith("#")]
    rows = [ln.split()[:4] for ln in lines[1:]]
    assert [(r[0], r[3]) for r in rows] == [
        ("1-8", "_"), ("12", "/ugu/"), ("16-17", "u:"), ("20", "/utu/"), ("22", "/iti/"),
        ("25", "@"), ("27", "/9n9/"), ("30", "/ata/"), ("35-36", "a:"), ("40", "/aka/"),
        ("47-55", "_")]
    assert all(len(ln.split()) == 4 + 6 for ln in lines[1:])  # six alpha columns


def test_keyframes_command_writes_csv_and_json(tmp_path, capsys):
    out = tmp_path / "k.csv"
    assert main(["keyframes", str(DATA / "oma.pho"), "-o", str(out)]) == 0
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert [r["viseme"] for r in rows] == ["_", "o:", "/ama/", "a", "_"]
    # segments numbered from 1, as `festvis segments` numbers them (o: is its segment 3)
    assert [r["segment"] for r in rows] == ["1", "3", "4", "5", "6"]
    # -o confirms on stderr, as curves -o does; stdout stays empty
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip().splitlines()[-1] == (
        f"festvis: 5 key frames (map default, 25 fps, first frame 0, segments from 1) -> {out}")
    assert main(["-q", "keyframes", str(DATA / "oma.pho"), "-o", str(out)]) == 0
    assert capsys.readouterr().err == ""
    out = tmp_path / "k.json"
    assert main(["keyframes", str(DATA / "oma.pho"), "--fps", "100", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["fps"] == 100.0


def test_curves_command(tmp_path, capsys):
    out, tg = tmp_path / "c.csv", tmp_path / "c.TextGrid"
    assert main(["curves", str(DATA / "lampe.pho"), "--coarticulation", "spline", "--fps", "50",
                 "-o", str(out), "--textgrid", str(tg)]) == 0
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert len(rows) == round(0.83 * 50)
    assert tg.read_text().startswith('File type = "ooTextFile"')
    assert main(["curves", str(DATA / "lampe.pho"), "--param", "cutoff=10", "-o",
                 str(tmp_path / "c.json")]) == 0
    doc = json.loads((tmp_path / "c.json").read_text())
    assert doc["coarticulation"]["params"]["cutoff"] == 10
    capsys.readouterr()
    assert main(["curves", str(DATA / "lampe.pho"), "--coarticulation", "ohman"]) == 0
    assert capsys.readouterr().out.startswith("frame,time,phone,jaw1")


@pytest.mark.parametrize("argv, message", [
    (["--coarticulation", "wobbly", "-o", "x.csv"], "no coarticulation model named 'wobbly'"),
    (["-o", "x.txt"], "written as .csv or .json"),
    (["--map", "nope", "-o", "x.csv"], "no viseme map named 'nope'"),
    (["--param", "nonsense=1", "-o", "x.csv"], "no parameter|unexpected keyword"),
    (["--textgrid", "x.txt", "-o", "x.csv"], "TextGrid"),
    (["--head", "missing.npz", "-o", "x.csv"], "missing.npz"),
    (["--fps", "0", "-o", "x.csv"], "frame rate"),
    (["--fps", "inf", "-o", "x.csv"], "--fps: frame rate"),
    (["--fps", "nan", "-o", "x.csv"], "--fps: frame rate"),
])
def test_curves_command_errors_are_one_line_and_write_nothing(tmp_path, capsys, argv, message,
                                                              monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["curves", str(DATA / "lampe.pho"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and __import__("re").search(message, err), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["curves", "keyframes"])
@pytest.mark.parametrize("make, message", [
    # Regressions: each of these was a traceback.
    (lambda d: ["--fps", "inf", "-o", str(d / "x.csv")], "--fps: frame rate"),
    (lambda d: ["--map", str(d / "binary.toml"), "-o", str(d / "x.csv")],
     r"binary\.toml: not UTF-8 text"),
    (lambda d: ["-o", str(d / "binary.toml" / "x.csv")], r"binary\.toml is not a directory"),
    (lambda d: ["-o", str(d / "taken.csv")], r"taken\.csv: cannot write: is a directory"),
])
def test_bad_map_and_output_paths_are_one_line_errors(tmp_path, capsys, command, make, message):
    (tmp_path / "binary.toml").write_bytes(bytes(range(256)))
    (tmp_path / "taken.csv").mkdir()
    assert main([command, str(DATA / "lampe.pho"), *make(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and __import__("re").search(message, err), err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["binary.toml", "taken.csv"]


def test_a_failing_textgrid_leaves_no_curves_file(tmp_path, capsys):
    (tmp_path / "taken.TextGrid").mkdir()
    argv = ["curves", str(DATA / "lampe.pho"), "-o", str(tmp_path / "c.csv"),
            "--textgrid", str(tmp_path / "taken.TextGrid")]
    assert main(argv) == 2
    assert "taken.TextGrid: cannot write" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["taken.TextGrid"]


def test_unknown_phone_in_the_input_is_reported_with_its_line(tmp_path, capsys):
    bad = tmp_path / "bad.pho"
    bad.write_text("_ 100\na 100\nQQ 100\n_ 100\n")
    assert main(["curves", str(bad), "-o", str(tmp_path / "c.csv")]) == 2
    err = capsys.readouterr().err
    assert "bad.pho:3" in err and "QQ" in err
    assert not (tmp_path / "c.csv").exists()


def test_a_viseme_the_model_lacks_is_a_model_error(model, tmp_path):
    from festvis.errors import ModelError

    vmap = tmp_path / "odd.toml"
    vmap.write_text("[vowels]\n'a' = { viseme = 'zz', class = 'a' }\n[consonants]\n'm' = {}\n")
    utt = load("mama.pho")
    with pytest.raises(ModelError, match=r"'zz'.*phone 'a'"):
        compute_curves(utt, model, viseme_map=vmap)
    # and a map file works from the command line
    out = tmp_path / "k.csv"
    vmap.write_text("[vowels]\n'a' = { viseme = 'a:', class = 'i' }\n[consonants]\n'm' = {}\n")
    assert main(["keyframes", str(DATA / "mama.pho"), "--map", str(vmap), "-o", str(out)]) == 0
    assert [r["viseme"] for r in csv.DictReader(io.StringIO(out.read_text()))] == [
        "_", "/imi/", "a:", "/imi/", "a:", "_"]


def test_curves_command_reads_standard_input():
    import sys

    pho = (DATA / "mama.pho").read_bytes()
    res = subprocess.run([sys.executable, "-m", "festvis", "curves", "-", "--fps", "10"],
                         input=pho, capture_output=True, timeout=120)
    assert res.returncode == 0, res.stderr
    rows = list(csv.DictReader(io.StringIO(res.stdout.decode())))
    assert len(rows) == round(0.825 * 10) and rows[3]["phone"] in ("a", "m")


def test_all_models_are_available_to_the_command():
    assert set(BUILTIN) <= set(available_models())
