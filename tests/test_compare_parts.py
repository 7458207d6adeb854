"""The pieces of ``festvis compare`` over plain arrays: measures, references, tables, page."""

from __future__ import annotations

import math
from html.parser import HTMLParser

import numpy as np
import pytest

from festvis.compare import metrics
from festvis.compare.events import Event, find_events
from festvis.compare.grid import compose, layout
from festvis.compare.html import Figure, Page, render_page
from festvis.compare.outdir import atomic_directory
from festvis.compare.reference import agreement, parse_reference, pearson
from festvis.compare.refset import find_pairs
from festvis.compare.table import Table, to_markdown
from festvis.errors import InputError, UsageError
from festvis.phonesets import features
from festvis.segments import Segment

FPS = 25.0
T = np.arange(0, 26) / FPS  # 0 .. 1 s


def ev(kind, start, end, prev_mid=None, next_mid=None, phone="p", index=1):
    return Event(kind, index, phone, start, end, start - 0.05 if prev_mid is None else prev_mid,
                 end + 0.05 if next_mid is None else next_mid)


# ----------------------------------------------------------------- events


def test_events_come_from_phone_features():
    segs = [Segment("_", 0, .1, "_"), Segment("pf", .1, .2, "pf"), Segment("OY", .2, .4, "OY"),
            Segment("aU", .4, .5, "aU"), Segment("v", .5, .6, "v"), Segment("m", .6, .7, "m"),
            Segment("t", .7, .8, "t")]
    kinds = [(e.index, e.kind) for e in find_events(segs, features)]
    assert kinds == [(0, "pause"), (1, "bilabial"), (1, "labiodental"), (2, "rounded_vowel"),
                     (2, "vowel"), (3, "vowel"), (4, "labiodental"), (5, "bilabial")]
    e = find_events(segs, features)[1]
    assert e.prev_mid == pytest.approx(0.05) and e.next_mid == pytest.approx(0.3)


# ----------------------------------------------------------------- event measures


def test_bilabial_closure_reached_with_interpolated_onset():
    aperture = np.interp(T, [0, .3, .4, .5, 1], [10, 10, 0, 10, 10])
    (r,) = metrics.bilabial_closure(T, aperture, [ev("bilabial", .35, .45)])
    assert r.reached and r.value == pytest.approx(0.0)
    # 1 mm is crossed at 0.39 s (linear between frames): 40 ms after the onset at 0.35 s
    assert r.onset_ms == pytest.approx(40.0)
    assert r.extremum_ms == pytest.approx(50.0)
    assert r.share == pytest.approx(0.2)  # closed 0.39 .. 0.41 of the 0.1 s segment


def test_closure_held_from_before_has_no_onset():
    aperture = np.interp(T, [0, .5, .6, 1], [0, 0, 10, 10])  # closed from rest
    (r,) = metrics.bilabial_closure(T, aperture, [ev("bilabial", .35, .45)])
    assert r.reached and r.share == 1.0 and math.isnan(r.onset_ms)


def test_bilabial_closure_missed_is_reported_not_hidden():
    aperture = np.interp(T, [0, .4, 1], [10, 4, 10])
    (r,) = metrics.bilabial_closure(T, aperture, [ev("bilabial", .35, .45)])
    assert not r.reached and r.value == pytest.approx(4.0) and math.isnan(r.onset_ms)
    assert r.share == 0.0


def test_labiodental_contact_uses_its_own_threshold():
    gap = np.interp(T, [0, .4, 1], [8, 1.4, 8])
    th = metrics.Thresholds(contact_mm=1.5)
    (r,) = metrics.labiodental_contact(T, gap, [ev("labiodental", .36, .44, phone="f")], th)
    assert r.reached and r.value == pytest.approx(1.4)
    (r,) = metrics.labiodental_contact(T, gap, [ev("labiodental", .36, .44, phone="f")])
    assert not r.reached


def test_rounding_lead_is_half_rise_before_vowel_onset():
    protrusion = np.interp(T, [0, .3, .5, 1], [0, 0, 4, 4])
    (r,) = metrics.rounding_lead(T, protrusion, [ev("rounded_vowel", .45, .6, phone="u:")])
    assert r.reached and r.value == pytest.approx(50.0)  # half rise at 0.40 s
    late = np.interp(T, [0, .5, .7, 1], [0, 0, 4, 4])
    (r,) = metrics.rounding_lead(T, late, [ev("rounded_vowel", .45, .8, phone="u:")])
    assert r.value == pytest.approx(-150.0)  # half rise at 0.60 s: a lag
    flat = np.zeros_like(T)
    (r,) = metrics.rounding_lead(T, flat, [ev("rounded_vowel", .45, .6, phone="u:")])
    assert not r.reached and math.isnan(r.value)


def test_vowel_undershoot_is_closest_approach_in_measure_space():
    m = np.stack([np.interp(T, [0, .48, 1], [0, 6, 0]), np.zeros_like(T)], axis=1)
    target = np.array([10.0, 3.0])
    (r,) = metrics.vowel_undershoot(T, m, [ev("vowel", .4, .6, phone="a:", index=2)],
                                    [(2, target)])
    assert r.value == pytest.approx(5.0) and not r.reached  # (6,0) vs (10,3)
    assert r.extremum_ms == pytest.approx(80.0)


def test_rest_in_pauses_and_share():
    m = np.stack([np.interp(T, [0, .2, .4, 1], [0, 0, 5, 5])], axis=1)
    (r,) = metrics.rest_in_pauses(T, m, [ev("pause", 0, .4, phone="_", index=0)], np.zeros(1))
    assert r.reached and r.value == 0.0
    assert r.share == pytest.approx((0.2 + 0.04) / 0.4)  # at rest until 1 mm at 0.24 s


def test_range_excess_and_smoothness():
    x = np.array([0.0, 1.0, 3.0, 2.0])
    e = metrics.range_excess("x", x, 0.5, 2.5)
    assert e.max_excess == pytest.approx(0.5) and e.share_outside == pytest.approx(0.5)
    s = metrics.smoothness("x", x, 10.0)
    assert s.max_step == pytest.approx(2.0)
    assert s.rms_jerk == pytest.approx(abs(2 - 3 * 3 + 3 * 1 - 0) * 1000)
    assert math.isnan(metrics.smoothness("x", x[:3], 10.0).rms_jerk)
    # a straight line has no jerk
    assert metrics.smoothness("x", np.arange(10.0), 25).rms_jerk == 0.0


def test_rms_jerk_of_known_motions():
    """Jerk against calculus, not against the code's own difference formula."""
    fps = 100.0
    t = np.arange(0, 1, 1 / fps)
    # x = k t^3 has the constant jerk 6k (third differences of a cubic are exact)
    assert metrics.smoothness("x", 2.5 * t**3, fps).rms_jerk == pytest.approx(15.0, rel=1e-9)
    # x = A sin(w t): jerk -A w^3 cos(w t), RMS A w^3 / sqrt(2) over whole periods
    amp, w = 3.0, 2 * np.pi * 4
    rms = metrics.smoothness("x", amp * np.sin(w * t), fps).rms_jerk
    assert rms == pytest.approx(amp * w**3 / np.sqrt(2), rel=0.03)  # sampling: 4 Hz at 100 Hz
    # a slower motion of the same path has (1/2)^3 of the jerk
    slow = metrics.smoothness("x", amp * np.sin(w / 2 * np.arange(0, 2, 1 / fps)), fps)
    assert slow.rms_jerk == pytest.approx(rms / 8, rel=0.02)


def test_range_excess_of_a_known_overshoot():
    # a half-sine bump to 1.3 over a range [0, 1]: 0.3 beyond, outside where sin > 1/1.3
    t = np.linspace(0, 1, 2001)
    x = 1.3 * np.sin(np.pi * t)
    e = metrics.range_excess("x", x, 0.0, 1.0)
    assert e.max_excess == pytest.approx(0.3, abs=1e-6)
    share = 1 - 2 * np.arcsin(1 / 1.3) / np.pi
    assert e.share_outside == pytest.approx(share, abs=1e-3)
    assert metrics.range_excess("x", -x, -1.3, 0.0).max_excess == 0.0


# ----------------------------------------------------------------- reference


def test_reference_csv_parsing_and_agreement():
    ref = parse_reference("# measured\ntime,frame,jaw1,lip_aperture\n0,0,1,5\n0.04,1,2,6\n"
                          "0.08,2,3,8\n", "r.csv")
    assert ref.params == ["jaw1"] and ref.measures == ["lip_aperture_mm"]
    assert not ref.has_all_params
    np.testing.assert_allclose(ref.times, [0, .04, .08])
    (a, b) = agreement("m", {"jaw1": np.array([1, 2, 4.0]),
                             "lip_aperture_mm": np.array([5, 6, 8.0])}, ref)
    assert a.rmse == pytest.approx(math.sqrt(1 / 3)) and a.r == pytest.approx(
        pearson([1, 2, 4], [1, 2, 3]))
    assert b.rmse == 0.0 and b.r == pytest.approx(1.0) and b.unit == "mm"
    ms = parse_reference("time_ms\tlips1\n0\t1\n40\t2\n")
    np.testing.assert_allclose(ms.times, [0, .04])


@pytest.mark.parametrize(("text", "line", "what"), [
    ("jaw1,lips1\n1,2\n", 1, "no time column"),
    ("time,foo\n0,1\n", 1, "no parameter or measure column"),
    ("time,jaw1\n0,1\n0.04,x\n", 3, "not a number"),
    ("time,jaw1\n0,1\n0,2\n", 3, "does not increase"),
    ("time,jaw1,lips1\n0,1\n", 2, "expected 3 columns"),
])
def test_reference_errors_name_file_and_line(text, line, what):
    with pytest.raises(InputError) as err:
        parse_reference(text, "bad.csv")
    assert f"bad.csv:{line}: " in str(err.value) and what in str(err.value)


def test_reference_pairs(tmp_path):
    (tmp_path / "a.lab").write_text("x")
    (tmp_path / "a.csv").write_text("x")
    (tmp_path / "b.pho").write_text("x")
    (tmp_path / "b.csv").write_text("x")
    pairs = find_pairs([tmp_path])
    assert [(p.name, p.segmentation.name, p.reference.name) for p in pairs] == [
        ("a", "a.lab", "a.csv"), ("b", "b.pho", "b.csv")]
    assert [p.name for p in find_pairs([tmp_path / "b.pho", tmp_path / "a.csv"])] == ["a", "b"]
    (tmp_path / "c.lab").write_text("x")
    with pytest.raises(InputError, match=r"no reference trajectory c\.csv"):
        find_pairs([tmp_path / "c.lab"])
    (tmp_path / "a.TextGrid").write_text("x")
    with pytest.raises(InputError, match="more than one segmentation"):
        find_pairs([tmp_path])


# ----------------------------------------------------------------- tables, page, grid, outdir


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.links += [v for k, v in attrs if k in ("src", "href") and v]


def test_page_is_offline_and_escaped():
    t = Table("T <1>", ["a", "b|c"], [["1", "<script>"]], note="n", align=["l", "r"])
    html = render_page(Page("Title & co", meta=[("input", "x.lab")],
                            figures=[Figure("plots/p.svg", "params", [("PNG", "plots/p.png")])],
                            tables=[t], video="compare.mp4", downloads=[("CSV", "summary.csv")]))
    p = _Links()
    p.feed(html)
    assert sorted(p.links) == ["compare.mp4", "compare.mp4", "plots/p.png", "plots/p.svg",
                               "summary.csv"]
    assert "<script>" not in html and "&lt;script&gt;" in html
    md = to_markdown(t)
    assert "| a | b\\|c |" in md and "| --- | ---: |" in md


def test_grid_labels_cells():
    g = layout(2, (64, 48))
    assert (g.rows, g.cols) == (1, 2) and g.size[0] % 2 == 0 and g.size[1] % 2 == 0
    frames = [np.full((48, 64, 3), 200, np.uint8), np.full((48, 64, 3), 50, np.uint8)]
    out = compose(frames, ["spline", "cohen-massaro"], g, footer="a:")
    assert out.shape == (g.size[1], g.size[0], 3)
    assert (out[g.label_h + 10, 10] == 200).all() and (out[g.label_h + 10, 64 + 10] == 50).all()
    band = out[: g.label_h, :64]
    assert band.max() > 200 and band.min() < 40  # text drawn on the dark band
    assert layout(5, (10, 10)).cols == 3 and layout(5, (10, 10)).rows == 2
    with pytest.raises(ValueError, match="cells are 64x48"):
        compose([np.zeros((10, 10, 3), np.uint8)], ["x"], layout(1, (64, 48)))


def test_atomic_directory_replaces_only_reports(tmp_path):
    target = tmp_path / "rep"
    with atomic_directory(target, "report.json") as d:
        (d / "report.json").write_text("{}")
        (d / "a.txt").write_text("1")
    assert (target / "a.txt").read_text() == "1"
    with pytest.raises(RuntimeError), atomic_directory(target, "report.json") as d:
        (d / "report.json").write_text("{}")
        raise RuntimeError("boom")
    assert (target / "a.txt").read_text() == "1"  # untouched by the failed run
    with atomic_directory(target, "report.json") as d:
        (d / "report.json").write_text("{}")
    assert not (target / "a.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]  # no temporary left behind
    other = tmp_path / "other"
    other.mkdir()
    (other / "precious.txt").write_text("x")
    with pytest.raises(UsageError, match="not replacing"), atomic_directory(other, "report.json"):
        pass
    assert (other / "precious.txt").exists()
