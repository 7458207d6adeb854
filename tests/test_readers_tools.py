"""Readers on files that real Festival and real Praat write during the test."""

from __future__ import annotations

import subprocess

import pytest

from festvis.errors import InputError
from festvis.phonesets import canonicalize
from festvis.readers import read
from tests.conftest import require_tool


@pytest.fixture(scope="module")
def festival_files(tmp_path_factory):
    festival = require_tool("festival", "writes utt.save / utt.save.segs files")
    d = tmp_path_factory.mktemp("festival")
    script = d / "save.scm"
    script.write_text(
        '(set! u (utt.synth (Utterance Text "Hello world, this is festival.")))\n'
        f'(utt.save.segs u "{d}/u.segs")\n'
        f'(utt.save u "{d}/u.utt")\n'
        f"(utt.save.relation u 'Segment \"{d}/u.rel\")\n"
        f"(utt.save.relation u 'Word \"{d}/words.rel\")\n")
    res = subprocess.run([festival, "-b", str(script)], capture_output=True, timeout=120)
    assert res.returncode == 0, res.stderr.decode()
    return d


def test_festival_segs_utt_and_relation_agree(festival_files):
    segs = read(festival_files / "u.segs")
    utt = read(festival_files / "u.utt")
    rel = read(festival_files / "u.rel")
    assert segs.format == rel.format == "festival-segs" and utt.format == "est-utt"
    assert segs.labels() == utt.labels() == rel.labels()
    assert segs.labels()[:3] == ["pau", "hh", "ax"]
    for a, b, c in zip(segs.segments, utt.segments, rel.segments, strict=True):
        assert a.end == pytest.approx(b.end, abs=1e-4)
        assert c.end == pytest.approx(b.end, abs=1e-5)
    assert [w.text for w in utt.words] == ["Hello", "world", "this", "is", "festival"]
    out = canonicalize(utt)
    assert out.phoneset == "radio"
    assert out.phones()[:5] == ["_", "h", "@", "l", "o:"]


def test_festival_files_sniffed_without_extension(festival_files):
    for name, fmt in (("u.segs", "festival-segs"), ("u.utt", "est-utt")):
        plain = festival_files / f"noext_{fmt}"
        plain.write_bytes((festival_files / name).read_bytes())
        assert read(plain).format == fmt


@pytest.fixture(scope="module")
def praat_files(tmp_path_factory):
    praat = require_tool("praat_nogui", "writes TextGrids")
    d = tmp_path_factory.mktemp("praat")
    script = d / "save.praat"
    script.write_text(
        'Create TextGrid: 0, 0.5, "phones", ""\n'
        'Insert boundary: 1, 0.2\nSet interval text: 1, 1, "a:"\n'
        'Set interval text: 1, 2, "t"\n'
        f'Save as binary file: "{d}/bin.TextGrid"\n'
        f'Save as short text file: "{d}/short.TextGrid"\n'
        f'Save as text file: "{d}/long.TextGrid"\n', encoding="utf-8")
    res = subprocess.run([praat, "--run", str(script)], capture_output=True, timeout=60)
    assert res.returncode == 0, res.stderr.decode()
    return d


def test_praat_short_and_long_text(praat_files):
    short = read(praat_files / "short.TextGrid")
    long = read(praat_files / "long.TextGrid")
    assert short.labels() == long.labels() == ["a:", "t"]
    assert [s.end for s in short.segments] == pytest.approx([0.2, 0.5])


def test_praat_binary_textgrid_asks_to_resave(praat_files):
    path = praat_files / "bin.TextGrid"
    assert path.read_bytes().startswith(b"ooBinaryFile")
    with pytest.raises(InputError, match=r"Praat binary file.*save it as a text file"):
        read(path)
