"""One frame-rate rule and one frame-size rule: the same limits and the same message from
every command, a batch manifest and the library, each naming the option as its caller
knows it (``--fps`` on the command line, ``column 'fps'`` in a manifest, ``fps`` in the
library)."""

from __future__ import annotations

from pathlib import Path

import pytest

from festvis.batch import Defaults
from festvis.batch.config import RowFailure, resolve_manifest
from festvis.batch.manifest import read_manifest
from festvis.cli import main
from festvis.errors import UsageError

PHO = str(Path(__file__).parent / "data" / "lampe.pho")
FPS_RULE = "frame rate must be more than 0 and at most 1000 frames/s, not 5000"
SIZE_RULE = "frame size must be WIDTHxHEIGHT in pixels, each from 16 to 8192, not '8x8'"


@pytest.mark.parametrize("words", [
    ["curves", PHO, "-o", "x.csv"],
    ["render", PHO, "-o", "x.mp4"],
    ["keyframes", PHO],
    ["compare", PHO, "-o", "out"],
    ["fit", PHO, "-o", "x.toml"],
    ["batch", "m.csv", "-o", "out"],
], ids=lambda w: w[0])
def test_fps_rule_on_the_command_line(words, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.csv").write_text("id,input\na,Hallo\n", encoding="utf-8")
    assert main([*words, "--fps", "5000"]) == 2
    err = capsys.readouterr().err
    assert err == f"festvis: error: --fps: {FPS_RULE}\n"


@pytest.mark.parametrize("words", [
    ["render", PHO, "-o", "x.mp4"],
    ["compare", PHO, "-o", "out"],
    ["batch", "m.csv", "-o", "out"],
], ids=lambda w: w[0])
def test_size_rule_on_the_command_line(words, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.csv").write_text("id,input\na,Hallo\n", encoding="utf-8")
    assert main([*words, "--size", "8x8"]) == 2
    assert capsys.readouterr().err == f"festvis: error: --size: {SIZE_RULE}\n"


def test_the_rules_in_a_manifest_name_the_column(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("id,input,fps,size\nf,Hallo,5000,\ns,Hallo,,8x8\n", encoding="utf-8")
    items = resolve_manifest(read_manifest(path), tmp_path / "out", Defaults())
    reasons = {f.id: f.reason for f in items if isinstance(f, RowFailure)}
    assert reasons["f"].endswith(f"column 'fps': {FPS_RULE}")
    assert reasons["s"].endswith(f"column 'size': {SIZE_RULE}")


def test_the_rules_in_the_library_name_the_argument():
    import festvis
    from festvis.options import parse_size

    utt = festvis.read(PHO)
    with pytest.raises(UsageError) as info:
        festvis.compute_curves(utt, fps=5000)
    assert str(info.value) == f"fps: {FPS_RULE}"
    with pytest.raises(UsageError) as info:
        parse_size("8x8")
    assert str(info.value) == f"size: {SIZE_RULE}"
