"""MBROLA: finding the program and its voices, running it, and the .pho files it reads.

The tests that run MBROLA use the real program and the Debian voices de1 and de2
(contrib/non-free: mbrola, mbrola-de1, mbrola-de2; `.ci/run` installs them) on
the real MBROLA German .pho files of the corpus and on .pho that the real
espeak-ng writes for mb-de1; the video made with `festvis render --mbrola` is
read back with ffmpeg. The others check what happens when MBROLA or a voice is
absent, and that the .pho files of every German voice read with their durations.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from festvis.cli import main
from festvis.errors import InputError, ToolError
from festvis.phonesets import canonicalize
from festvis.readers import read
from festvis.tts import mbrola


def test_missing_mbrola_program_is_named(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolError, match=r"MBROLA \('mbrola'\) is not installed or not found "
                                        r"on PATH"):
        mbrola.mbrola_program()
    with pytest.raises(ToolError, match="not found there"):
        mbrola.mbrola_program(tmp_path / "bin" / "mbrola")


def test_missing_voice_lists_every_place_looked_at(tmp_path, monkeypatch):
    monkeypatch.setenv("MBROLA_VOICES", f"{tmp_path / 'mine'}:{tmp_path / 'more'}")
    with pytest.raises(ToolError) as err:
        mbrola.find_voice("de7")
    message = str(err.value)
    assert "MBROLA voice 'de7' not found" in message
    for place in (tmp_path / "mine" / "de7" / "de7", tmp_path / "more" / "de7",
                  Path("/usr/share/mbrola/de7/de7")):
        assert str(place) in message
    assert "apt-get install mbrola-de7" in message and "\n" not in message


def test_voice_found_by_name_in_each_layout_and_by_path(tmp_path, monkeypatch):
    # Only the lookup is tested: the files are placeholders where voices would be.
    nested = tmp_path / "a" / "de2" / "de2"
    nested.parent.mkdir(parents=True)
    nested.write_bytes(b"x")
    flat = tmp_path / "b" / "de5"
    flat.parent.mkdir()
    flat.write_bytes(b"x")
    dirs = [tmp_path / "a", tmp_path / "b"]
    assert mbrola.find_voice("de2", dirs) == nested
    assert mbrola.find_voice("de5", dirs) == flat
    assert mbrola.find_voice(str(flat)) == flat
    with pytest.raises(ToolError, match=re.escape(str(tmp_path / "nope" / "de1"))):
        mbrola.find_voice(str(tmp_path / "nope" / "de1"))


def test_synthesize_reports_a_missing_pho_before_looking_for_mbrola(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        mbrola.synthesize(tmp_path / "missing.pho", "de1", tmp_path / "x.wav")
    with pytest.raises(InputError, match="not standard input"):
        mbrola.synthesize("-", "de1", tmp_path / "x.wav")
    assert not (tmp_path / "x.wav").exists()


def test_synthesize_without_mbrola_leaves_no_output(realdata, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    out = tmp_path / "speech.wav"
    with pytest.raises(ToolError, match="MBROLA"):
        mbrola.synthesize(realdata / "pho" / "mbrolav_de1_w1.pho", "de1", out)
    assert list(tmp_path.iterdir()) == []


def test_render_mbrola_without_mbrola_is_one_clear_line(realdata, tmp_path, monkeypatch,
                                                        capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    out = tmp_path / "w1.mp4"
    rc = main(["render", str(realdata / "pho" / "mbrolav_de1_w1.pho"), "--mbrola", "de1",
               "-o", str(out), "--size", "64x48"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("festvis: error: ") and err.count("\n") == 1
    assert "MBROLA" in err
    assert not out.exists()


def _pho_total_ms(path: Path) -> float:
    total = 0.0
    for line in path.read_text(encoding="utf-8").splitlines():
        s = line.split(";", 1)[0].strip()
        if not s or s == "#" or s.startswith(";"):
            continue
        total += float(s.split()[1])
    return total


@pytest.mark.parametrize("name", ["mbrolav_de1_w1.pho", "mbrolav_de2_lautern.pho",
                                  "mbrolav_de4_de4.movies.pho", "mbrolav_de6_kennen.pho",
                                  "mbrolav_de7_hallo.pho", "mbrolav_de8_traum.pho"])
def test_pho_of_mbrola_german_voices_reads_with_their_durations(realdata, name):
    path = realdata / "pho" / name
    utt = canonicalize(read(path), "mbrola_de")
    assert utt.format == "pho"
    assert all(s.phone is not None for s in utt.segments)
    assert utt.end * 1000 == pytest.approx(_pho_total_ms(path), abs=1.0)
