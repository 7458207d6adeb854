"""Comparison plots widen with the utterance, elide labels that do not fit, show the sound."""

from __future__ import annotations

import numpy as np
from PIL import Image

from festvis.compare.plots import (
    MAX_WIDTH_IN,
    MIN_WIDTH_IN,
    Series,
    Span,
    Wave,
    figure_width,
    plot_series,
)


def _utterance(seconds: float, phone_s: float = 0.08):
    n = int(seconds / phone_s)
    spans = [Span("aI" if k % 2 else "t", k * phone_s, (k + 1) * phone_s) for k in range(n)]
    t = np.linspace(0, seconds, int(seconds * 25) + 1)
    series = [Series("spline", t, {"jaw1": np.sin(t * 7)})]
    return spans, series


def test_width_follows_the_duration_between_bounds():
    assert figure_width(0.5) == MIN_WIDTH_IN
    assert figure_width(14.6) > 40          # 3 in per second: a 80 ms phone gets 0.24 in
    assert figure_width(14.6) == 0.9 + 3.0 * 14.6
    assert figure_width(300) == MAX_WIDTH_IN


def test_a_long_utterance_gives_a_wider_png(tmp_path):
    sizes = {}
    for seconds in (2.0, 14.6):
        spans, series = _utterance(seconds)
        png, svg = plot_series(tmp_path / f"p{seconds}", ["jaw1"], series, spans)
        sizes[seconds] = Image.open(png).size
        labels = svg.read_text().count("<!-- aI -->")
        assert labels == len(spans) // 2     # every phone label fits at this scale
    assert sizes[14.6][0] > 3.5 * sizes[2.0][0]
    assert sizes[14.6][1] == sizes[2.0][1]


def test_labels_that_do_not_fit_their_segment_are_left_out(tmp_path):
    # 60 s of 30 ms phones at the maximum width: 0.03 s * ~1 in/s is far too narrow
    spans, series = _utterance(60.0, phone_s=0.03)
    _, svg = plot_series(tmp_path / "long", ["jaw1"], series, spans)
    assert svg.read_text().count("<!-- aI -->") == 0


def test_the_waveform_is_drawn_above_the_panels(tmp_path):
    spans, series = _utterance(2.0)
    rate = 16000
    t = np.arange(2 * rate) / rate
    samples = np.where((t > 0.5) & (t < 1.0), 0.8 * np.sin(2 * np.pi * 200 * t), 0.0)
    plain, _ = plot_series(tmp_path / "plain", ["jaw1"], series, spans)
    png, svg = plot_series(tmp_path / "sound", ["jaw1"], series, spans,
                           wave=Wave(samples, rate))
    h0, h1 = Image.open(plain).size[1], Image.open(png).size[1]
    assert abs((h1 - h0) - 0.95 * 110) <= 1
    assert "<!-- sound -->" in svg.read_text()
    # the loud half second is dark in the sound strip, the silence around it is not
    im = np.asarray(Image.open(png).convert("L"), dtype=float)
    width_in = figure_width(2.0)
    left, right = 0.75 / width_in * im.shape[1], (1 - 0.15 / width_in) * im.shape[1]
    x = lambda s: int(left + s / 2.0 * (right - left))  # noqa: E731
    top = int(0.75 * 110)
    strip = im[top + 10: top + 50]
    assert strip[:, x(0.6):x(0.9)].min() < 100
    assert strip[:, x(1.3):x(1.8)].mean() > strip[:, x(0.6):x(0.9)].mean() + 30
