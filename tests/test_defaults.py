"""One set of defaults across the commands (the same option means the same thing)."""

from __future__ import annotations

import argparse

import imageio.v3 as iio
import numpy as np

from festvis.cli import build_parser, main


def _defaults(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args([*argv])


def test_unknown_is_error_in_every_command():
    for argv in (["say", "Hallo", "-o", "x.mp4"], ["render", "x.pho", "-o", "x.mp4"],
                 ["segments", "x.pho"], ["curves", "x.pho"], ["compare", "x.pho", "-o", "r"],
                 ["festival", "Hallo", "-o", "x.mp4"], ["keyframes", "x.pho"]):
        assert _defaults(*argv).unknown == "error", argv


def test_antialias_and_size_agree_between_render_model_show_and_compare():
    render = _defaults("render", "x.pho", "-o", "x.mp4")
    show = _defaults("model", "show", "-o", "x.png")
    compare = _defaults("compare", "x.pho", "-o", "r")
    assert render.antialias == show.antialias == "fxaa"
    assert render.size == "640x480"
    assert compare.size == render.size  # each head of the side-by-side video, one size rule


def test_model_show_all_is_a_sheet_of_mouths(tmp_path):
    from festvis.model import load_model

    n = len(load_model().viseme_labels)
    out = tmp_path / "sheet.png"
    assert main(["-q", "model", "show", "--all", "-o", str(out), "--columns", "8"]) == 0
    sheet = iio.imread(out)
    assert sheet.shape[1] == 8 * 240           # 240x180 tiles, not 480x480 heads
    rows = -(-n // 8)
    assert rows * 180 < sheet.shape[0] < rows * (180 + 60)
    # a mouth close-up: the first tile is mostly face (the whole head leaves ~70% background)
    tile = sheet[:180, :240].astype(int)
    grey = (107, 115, 122)  # the default background, #6b737a
    background = (np.abs(tile - grey).max(axis=2) <= 6).mean()
    assert background < 0.4
    # one viseme alone is still the whole head at 480x480
    single = tmp_path / "one.png"
    assert main(["-q", "model", "show", "-o", str(single)]) == 0
    image = iio.imread(single)
    assert image.shape[:2] == (480, 480)
    # MakeHuman head: 58 % (procedural: > 60 %)
    assert (np.abs(image.astype(int) - grey).max(axis=2) <= 6).mean() > 0.5
