"""``festvis compare`` on a real German utterance: report files, numbers, page, video."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from festvis.cli import main
from festvis.model import load_model

# "Die Temperaturen steigen auf vierzehn bis achtzehn Grad" (MBROLA de1 test file):
# bilabials /m p b/, labiodentals /f f/, rounded /u:/, the diphthongs /aI aU/, pauses.
SENTENCE = "mbrolav_de1_w5.pho"
MODELS = "spline,cohen-massaro"


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _num(text: str) -> float:
    return float(text) if text != "" else math.nan


@pytest.fixture(scope="module")
def sentence(realdata, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("in")
    p = d / "w5.pho"
    shutil.copy(realdata / "pho" / SENTENCE, p)
    return p


@pytest.fixture(scope="module")
def report(sentence, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rep") / "report"
    assert main(["-q", "compare", str(sentence), "--coarticulation", MODELS, "--no-video",
                 "-o", str(out)]) == 0
    return out


def _curves(sentence, d, fps):
    out = {}
    for model in MODELS.split(","):
        path = d / f"{model}-{fps}.csv"
        assert main(["-q", "curves", str(sentence), "--coarticulation", model,
                     "--fps", str(fps), "-o", str(path)]) == 0
        rows = _rows(path)
        out[model] = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]
                      if k != "phone"}
    return out


@pytest.fixture(scope="module")
def curves_of(sentence, tmp_path_factory):
    """The utterance through ``festvis curves`` for each model at the analysis rate."""
    return _curves(sentence, tmp_path_factory.mktemp("curves"), 100)


@pytest.fixture(scope="module")
def video_curves_of(sentence, tmp_path_factory):
    """The same at the video rate."""
    return _curves(sentence, tmp_path_factory.mktemp("curves25"), 25)


def test_report_has_every_part(report):
    for rel in ("index.html", "report.json", "summary.csv", "events.csv", "measures.md",
                "plots/parameters.png", "plots/parameters.svg", "plots/measures.png",
                "plots/measures.svg", "curves/spline.csv", "curves/cohen-massaro.csv"):
        assert (report / rel).is_file(), rel
    assert (report / "plots/parameters.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = (report / "plots/measures.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "</svg>" in svg
    assert not (report / "agreement.csv").exists()  # no reference given
    kinds = {(r["model"], r["kind"]) for r in _rows(report / "events.csv")}
    for model in MODELS.split(","):
        for kind in ("bilabial", "labiodental", "rounded_vowel", "vowel", "pause"):
            assert (model, kind) in kinds
    summary = {r["metric"]: r for r in _rows(report / "summary.csv")}
    assert summary["bilabial_closed"]["unit"] == "of 3"  # /m/ of Temperaturen, /b/ bis, /p/
    assert summary["labiodental_contact"]["unit"] == "of 2"  # the /f f/ of "auf vierzehn"
    md = (report / "measures.md").read_text()
    assert "| measure | unit | spline | cohen-massaro |" in md
    assert "## Bilabial closure" in md and "## Anticipatory rounding" in md
    doc = json.loads((report / "report.json").read_text())
    assert [m["label"] for m in doc["models"]] == ["spline", "cohen-massaro"]
    assert sorted(doc["files"]) == doc["files"] and "index.html" in doc["files"]


def _window_min(times, x, t0, t1):
    """Smallest value of the piecewise-linear track on [t0, t1] (recomputed here)."""
    inner = x[(times > t0) & (times < t1)]
    ends = np.interp([t0, t1], times, x)
    return float(min(np.min(inner, initial=np.inf), ends.min()))


def test_numbers_agree_with_festvis_curves(report, curves_of, video_curves_of):
    events = _rows(report / "events.csv")
    summary = {r["metric"]: r for r in _rows(report / "summary.csv")}
    head = load_model()
    lo, hi = head.viseme_alpha.min(axis=0), head.viseme_alpha.max(axis=0)
    params = ("jaw1", "lips1", "lips2", "lips3", "jaw2", "lar1")
    for model, c in curves_of.items():
        t = c["time"]
        checked = 0
        for e in events:
            if e["model"] != model:
                continue
            t0, t1 = float(e["start"]), float(e["end"])
            track = {"bilabial": "lip_aperture_mm",
                     "labiodental": "lowerlip_teeth_mm"}.get(e["kind"])
            if track is None:
                continue
            expect = _window_min(t, c[track], t0, t1)
            assert float(e["value"]) == pytest.approx(expect, abs=2e-4), (model, e)
            assert (e["reached"] == "1") == (expect <= 1.0)
            v = video_curves_of[model]
            on_frames = (v["time"] >= t0 - 1e-9) & (v["time"] < t1 - 1e-9)
            assert (e["visible"] == "1") == bool(np.any(v[track][on_frames] <= 1.0))
            checked += 1
        assert checked == 5  # 3 bilabials + 2 labiodentals
        jerk = np.diff(c["lip_aperture_mm"], 3) * 100.0**3 / 1000  # m/s^3
        assert summary["rms_jerk_lip_aperture"]["unit"] == "m/s^3"
        assert _num(summary["rms_jerk_lip_aperture"][model]) == pytest.approx(
            np.sqrt(np.mean(jerk**2)), rel=1e-3)
        assert _num(summary["max_step_jaw_opening"][model]) == pytest.approx(
            np.abs(np.diff(video_curves_of[model]["jaw_opening_mm"])).max(), abs=2e-4)
        alpha = np.stack([c[p] for p in params], axis=1)
        over = np.maximum(alpha - hi, 0) + np.maximum(lo - alpha, 0)
        assert _num(summary["overshoot_parameters"][model]) == pytest.approx(over.max(),
                                                                             abs=2e-6)
    # the spline overshoots the corpus range, the dominance model (a weighted mean) never does
    assert _num(summary["overshoot_parameters"]["cohen-massaro"]) == 0.0
    # the report's own curve files are `festvis curves` output
    rows = _rows(report / "curves" / "cohen-massaro.csv")
    np.testing.assert_allclose([float(r["lips1"]) for r in rows], curves_of["cohen-massaro"]
                               ["lips1"])


def test_reference_from_one_model_matches_it(sentence, curves_of, tmp_path):
    ref = tmp_path / "spline.csv"  # at 25 frames/s: each model is evaluated at these times
    assert main(["-q", "curves", str(sentence), "--coarticulation", "spline", "-o",
                 str(ref)]) == 0
    out = tmp_path / "rep"
    assert main(["-q", "compare", str(sentence), "--coarticulation", MODELS, "--reference",
                 str(ref), "--no-video", "-o", str(out)]) == 0
    rows = _rows(out / "agreement.csv")
    by = {(r["model"], r["quantity"]): r for r in rows}
    assert {q for _, q in by} >= {"jaw1", "lar1", "lip_aperture_mm", "lowerlip_teeth_mm"}
    for q in ("jaw1", "lips1", "lip_aperture_mm", "jaw_opening_mm"):
        assert float(by[("spline", q)]["rmse"]) < 1e-3  # only the CSV's rounding
        assert float(by[("spline", q)]["r"]) == pytest.approx(1.0, abs=1e-6)
        assert float(by[("cohen-massaro", q)]["rmse"]) > 10 * float(by[("spline", q)]["rmse"])
    html = (out / "index.html").read_text()
    assert "Agreement with the reference" in html


class _Resources(HTMLParser):
    def __init__(self):
        super().__init__()
        self.urls: list[tuple[str, str]] = []

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("src", "href", "poster", "data", "srcset") and v is not None:
                self.urls.append((tag, v))


def test_html_page_works_offline(report):
    html = (report / "index.html").read_text()
    parser = _Resources()
    parser.feed(html)
    assert parser.urls, "the page shows no plots"
    for tag, url in parser.urls:
        assert "://" not in url and not url.startswith("//"), (tag, url)
        assert (report / url).is_file(), url
    assert "http://" not in html and "https://" not in html
    assert "<script" not in html and "@import" not in html and "url(" not in html
    srcs = [u for t, u in parser.urls if t == "img"]
    assert srcs == ["plots/parameters.svg", "plots/measures.svg"]
    for title in ("Summary", "Bilabial closure", "Labiodental contact", "Anticipatory rounding",
                  "Vowel targets", "Rest in pauses"):
        assert f"<h2>{title}</h2>" in html
    assert "No video in this report" in html  # written with --no-video, and says so


def test_side_by_side_video_with_audio(sentence, tmp_path):
    import imageio.v2 as imageio
    import imageio_ffmpeg

    from festvis.wav import write_wav

    rate, dur = 16000, 2.88
    tone = (0.2 * np.sin(2 * np.pi * 220 * np.arange(int(rate * dur)) / rate) * 32767)
    wav = tmp_path / "w5.wav"
    write_wav(wav, tone.astype(np.int16), rate)
    out = tmp_path / "rep"
    assert main(["-q", "compare", str(sentence), "--coarticulation", MODELS, "--audio", str(wav),
                 "--size", "96x72", "--fps", "12.5", "-o", str(out)]) == 0
    video = out / "compare.mp4"
    with imageio.get_reader(video, "ffmpeg") as reader:
        frames = np.stack([f for f in reader])  # not list(): its len() is inf
    n = round(2.88 * 12.5)
    assert frames.shape[0] == n
    h, w = frames.shape[1:3]
    assert w == 2 * 96 and h > 72  # two heads side by side, name bands
    # the two heads differ somewhere (different models, same frames)
    left, right = frames[:, 20:70, :96].astype(int), frames[:, 20:70, 96:].astype(int)
    assert np.abs(left - right).max() > 30
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(video)],
                           capture_output=True, text=True)
    assert "Audio: aac" in probe.stderr and "Video: h264" in probe.stderr
    assert 'src="compare.mp4"' in (out / "index.html").read_text()


def test_bad_input_is_one_line_and_writes_nothing(sentence, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["compare", str(sentence), "--coarticulation", "spline,nosuch", "--no-video",
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "nosuch" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []
    bad = tmp_path / "ref.csv"
    bad.write_text("time,jaw1\n0,0\n0.04,zero\n")
    assert main(["compare", str(sentence), "--reference", str(bad), "--no-video",
                 "-o", str(out)]) == 2
    assert f"{bad}:3: column 'jaw1': 'zero' is not a number" in capsys.readouterr().err
    assert not out.exists()
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "thesis.tex").write_text("x")
    assert main(["compare", str(sentence), "--no-video", "-o", str(keep)]) == 2
    assert "not replacing" in capsys.readouterr().err and (keep / "thesis.tex").exists()
    assert main(["compare", str(sentence), "--coarticulation", "spline,spline", "--no-video",
                 "-o", str(out)]) == 2
    assert "more than once" in capsys.readouterr().err


def test_report_is_deterministic(tmp_path):
    pho = tmp_path / "bam.pho"
    pho.write_text("_ 200\nb 70\na: 180\nm 80\n_ 150\n")
    digests = []
    for k in range(2):
        out = tmp_path / f"rep{k}"
        assert main(["-q", "compare", str(pho), "--no-video", "-o", str(out)]) == 0
        digests.append({p.relative_to(out).as_posix(): p.read_bytes()
                        for p in sorted(out.rglob("*")) if p.is_file()})
    assert digests[0].keys() == digests[1].keys()
    for name, data in digests[0].items():
        assert data == digests[1][name].replace(b"rep1", b"rep0"), name


def test_mouth_framing_is_a_close_up():
    from festvis.compare.video import head_scene

    head = load_model()
    corners = head.points(head.alpha_of("_"))[[head.landmark("lip_corner_left"),
                                                 head.landmark("lip_corner_right")]]
    widths = {}
    for framing in ("head", "mouth"):
        scene = head_scene(head, (160, 120), "front", framing)
        xy = scene.camera.project(corners, scene.size)
        widths[framing] = abs(xy[0, 0] - xy[1, 0])
    assert widths["mouth"] > 3 * widths["head"]  # the mouth fills the cell
    assert widths["mouth"] < 160
