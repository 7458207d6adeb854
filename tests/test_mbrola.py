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

import numpy as np
import pytest
from conftest import require_tool

from festvis.cli import main
from festvis.errors import InputError, ToolError
from festvis.phonesets import canonical_phones, canonicalize, load_phoneset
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
    raw = read(path)
    utt = canonicalize(raw, "mbrola_de")
    assert utt.format == "pho"
    # German SAMPA onto itself: every label is its own canonical phone (or a sequence)
    ps = load_phoneset("mbrola_de")
    assert utt.phones() == [p for s in raw.segments for p in ps.lookup(s.label)]
    assert set(utt.phones()) <= set(canonical_phones())
    same = [(s.label, s.phone) for s in utt.segments if s.label in canonical_phones()]
    assert same and all(label == phone for label, phone in same)
    assert utt.end * 1000 == pytest.approx(_pho_total_ms(path), abs=1.0)


# --- running the real MBROLA ---------------------------------------------------------------

#: The real MBROLA German .pho files of the corpus for the two installed voices.
DE1 = ["mbrolav_de1_demo.pho", "mbrolav_de1_w1.pho", "mbrolav_de1_w5.pho", "mbrolav_de1_w6.pho",
       "mbrolav_de1_w7.pho", "mbrolav_de1_w8.pho", "mbrolav_de1_w9.pho",
       "mbrolav_de1_weather.pho", "mbrolav_de1_wetter2.pho"]
DE2 = ["mbrolav_de2_lautern.pho", "mbrolav_de2_tts.pho", "mbrolav_de2_wetter.pho"]

#: MBROLA builds the wave from whole pitch periods, so its length is the sum of the .pho
#: durations only to within about one period (under 10 ms on these files).
LENGTH_TOLERANCE_S = 0.012


@pytest.fixture
def mbrola_exe() -> str:
    return require_tool("mbrola", "MBROLA (Debian contrib/non-free: mbrola mbrola-de1 "
                                  "mbrola-de2)")


def _wave(path: Path):
    """(rate Hz, mono float samples in -1..1) of a 16-bit RIFF wave, checked to be one."""
    import numpy as np
    from scipy.io import wavfile

    assert path.read_bytes()[:4] == b"RIFF"
    rate, data = wavfile.read(path)
    assert data.dtype == np.int16 and data.ndim == 1
    return rate, data.astype(float) / 32768.0


def _central_rms(samples, rate: int, start: float, end: float) -> float:
    """RMS of the middle half of ``start .. end`` (s): away from the diphone joins."""
    import numpy as np

    a, b = start + (end - start) / 4, end - (end - start) / 4
    part = samples[int(a * rate):int(b * rate)]
    return float(np.sqrt(np.mean(part ** 2)))


def _check_wave_follows_pho(wav: Path, pho: Path) -> None:
    """The wave lasts the .pho's durations, sounds on its vowels and is silent in its pauses."""
    from festvis.phonesets import features

    rate, samples = _wave(wav)
    assert rate == 16000
    assert len(samples) / rate == pytest.approx(_pho_total_ms(pho) / 1000,
                                                abs=LENGTH_TOLERANCE_S)
    utt = canonicalize(read(pho), "mbrola_de")
    vowels = [_central_rms(samples, rate, s.start, s.end) for s in utt.segments
              if features(s.phone).kind == "vowel"]
    pauses = [_central_rms(samples, rate, s.start, s.end) for s in utt.segments
              if s.phone == "_" and s.end - s.start >= 0.05]
    assert vowels and min(vowels) > 0.01  # every vowel is heard ...
    if pauses:  # ... where the .pho puts it: the pauses are (nearly) silent
        assert max(pauses) < min(vowels) / 10


@pytest.mark.parametrize("name", DE1 + DE2)
def test_synthesize_real_pho_with_its_voice(mbrola_exe, realdata, tmp_path, name):
    pho = realdata / "pho" / name
    voice = name.split("_")[1]
    out = tmp_path / "speech.wav"
    assert mbrola.synthesize(pho, voice, out) == out
    _check_wave_follows_pho(out, pho)
    assert [p.name for p in tmp_path.iterdir()] == ["speech.wav"]  # no temporary left


def test_installed_voices_are_found_by_name_espeak_name_and_directory(mbrola_exe):
    de1 = mbrola.find_voice("de1")
    assert de1.is_file() and de1.name == "de1"
    assert mbrola.find_voice("mb-de1") == de1
    assert mbrola.find_voice(str(de1.parent)) == de1
    assert mbrola.find_voice(str(de1)) == de1


def test_output_is_a_riff_wave_whatever_its_suffix(mbrola_exe, realdata, tmp_path):
    pho = realdata / "pho" / "mbrolav_de1_w7.pho"
    out = mbrola.synthesize(pho, "de1", tmp_path / "speech.au")
    _check_wave_follows_pho(out, pho)
    assert [p.name for p in tmp_path.iterdir()] == ["speech.au"]


def test_a_missing_diphone_names_the_pho_line_and_leaves_the_old_output(mbrola_exe, realdata,
                                                                       tmp_path):
    # de1's breath "at" (line 19 of w7) is not a phone of de2
    pho = realdata / "pho" / "mbrolav_de1_w7.pho"
    assert pho.read_text(encoding="latin-1").splitlines()[18].split()[0] == "at"
    out = tmp_path / "speech.wav"
    out.write_bytes(b"previous")
    with pytest.raises(InputError) as err:
        mbrola.synthesize(pho, "de2", out)
    message = str(err.value)
    assert message.startswith(f"{pho}:19: MBROLA voice 'de2' ")
    assert "has no diphone _-at" in message and "\n" not in message
    assert out.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["speech.wav"]


def test_ignore_missing_diphones_replaces_them_by_silence(mbrola_exe, realdata, tmp_path):
    pho = realdata / "pho" / "mbrolav_de1_w7.pho"
    out = mbrola.synthesize(pho, "de2", tmp_path / "speech.wav", ignore_missing_diphones=True)
    _check_wave_follows_pho(out, pho)
    # de2 has no diphones _-at and at-_: the breath 'at' (line 19) and the pause after it
    # come out as digital silence, where de1, which has them, breathes audibly
    rate, wave = _wave(out)
    breath = next(s for s in read(pho).segments if s.label == "at")
    start, end = int(breath.start * rate), int(breath.end * rate)
    assert end - start >= 0.19 * rate
    assert np.abs(wave[start:]).max() == 0.0
    assert np.abs(wave[:start]).max() > 0.1  # the speech before it is there
    _, de1 = _wave(mbrola.synthesize(pho, "de1", tmp_path / "de1.wav"))
    assert np.abs(de1[start:end]).max() > 0.01


def test_mbrola_errors_are_one_line_naming_the_pho(mbrola_exe, tmp_path, monkeypatch):
    bad = tmp_path / "bad pitch.pho"
    bad.write_text("_ 100\n; a comment\na 100 50 x\n_ 100\n", encoding="ascii")
    with pytest.raises(InputError, match=re.escape(f"{bad}:3: MBROLA cannot read the line "
                                                   "'a 100 50 x'")):
        mbrola.synthesize(bad, "de1", tmp_path / "x.wav")
    monkeypatch.chdir(tmp_path)
    Path("-e.pho").write_text("; nothing to say\n", encoding="ascii")  # looks like an option
    with pytest.raises(InputError, match=r"^-e\.pho: MBROLA made no sound"):
        mbrola.synthesize("-e.pho", "de1", "x.wav")
    readme = tmp_path / "de1.txt"
    readme.write_text("This is the readme of de1, not the voice.\n", encoding="ascii")
    with pytest.raises(ToolError, match="is not an MBROLA voice database"):
        mbrola.synthesize(bad, str(readme), tmp_path / "x.wav")
    truncated = tmp_path / "de1-truncated"  # a voice file cut short: MBROLA crashes on it
    truncated.write_bytes(mbrola.find_voice("de1").read_bytes()[:2000])
    good = tmp_path / "good.pho"
    good.write_text("_ 100\na 150 50 120\n_ 100\n", encoding="ascii")
    mbrola.synthesize(good, "de1", tmp_path / "good.wav")  # (it is a good .pho)
    with pytest.raises(ToolError, match=re.escape(f"{good}: MBROLA ") + r"(crashed|failed)"):
        mbrola.synthesize(good, str(truncated), tmp_path / "x.wav")
    assert not (tmp_path / "x.wav").exists()


def test_render_with_mbrola_muxes_mbrolas_wave(mbrola_exe, realdata, tmp_path):
    import numpy as np

    from festvis.render.probe import probe, read_audio_track

    pho = realdata / "pho" / "mbrolav_de1_w7.pho"
    out = tmp_path / "out dir" / "w7 video.mp4"
    assert main(["-q", "render", str(pho), "--mbrola", "de1", "-o", str(out),
                 "--size", "64x48"]) == 0
    rate, wave = _wave(mbrola.synthesize(pho, "de1", tmp_path / "ref.wav"))
    seconds = len(wave) / rate
    info = probe(out)
    assert info.codecs("audio") == ["aac"] and info.audio_rate == rate
    assert abs(info.n_frames / info.fps - seconds) <= 1 / info.fps
    assert abs(info.audio_samples / info.audio_rate - seconds) <= 1 / info.fps
    track = read_audio_track(out)
    n = len(wave)
    # MBROLA's wave, sample for sample from the first one (AAC only blurs it) ...
    assert np.corrcoef(wave, track[:n])[0, 1] > 0.99
    assert np.corrcoef(wave[:-16], track[16:n])[0, 1] < 0.5  # (1 ms late would not do)
    assert np.abs(track[n:]).max(initial=0.0) < 1e-3  # ... then silence to the last frame


def test_render_with_a_voice_lacking_a_diphone_is_one_line(mbrola_exe, realdata, tmp_path,
                                                          capsys):
    pho = realdata / "pho" / "mbrolav_de1_w7.pho"
    out = tmp_path / "w7.mp4"
    rc = main(["render", str(pho), "--mbrola", "de2", "-o", str(out), "--size", "64x48"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err[-1].startswith(f"festvis: error: {pho}:19: MBROLA voice 'de2' ")
    assert not any(line.startswith("festvis: error") for line in err[:-1])
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_render_mbrola_ignore_missing_renders_with_the_lacking_voice(mbrola_exe, realdata,
                                                                    tmp_path):
    from festvis.render.probe import probe

    pho = realdata / "pho" / "mbrolav_de1_w7.pho"  # de2 lacks the breath diphone at line 19
    out = tmp_path / "w7.mp4"
    assert main(["-q", "render", str(pho), "--mbrola", "de2", "--mbrola-ignore-missing",
                 "-o", str(out), "--size", "64x48"]) == 0
    info = probe(out)
    assert info.codecs("audio") == ["aac"]
    assert abs(info.audio_samples / info.audio_rate - info.n_frames / info.fps) <= 1 / info.fps


def test_mbrola_ignore_missing_without_mbrola_is_a_usage_error(realdata, tmp_path, capsys):
    pho = realdata / "pho" / "mbrolav_de1_w7.pho"
    rc = main(["render", str(pho), "--mbrola-ignore-missing", "-o", str(tmp_path / "x.mp4")])
    assert rc == 2
    assert "--mbrola-ignore-missing needs --mbrola" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# --- espeak-ng's .pho for MBROLA voices ----------------------------------------------------

def _espeak_pho(tmp_path: Path, text: str, voice: str = "mb-de1") -> Path:
    import os
    import subprocess

    exe = require_tool("espeak-ng", "espeak-ng (Debian package espeak-ng)")
    env = {k: v for k, v in os.environ.items() if k != "ESPEAK_DATA_PATH"}
    proc = subprocess.run([exe, "-v", voice, "--pho", "-q", text], capture_output=True,
                          env=env, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    pho = tmp_path / "espeak.pho"
    pho.write_bytes(proc.stdout)
    return pho


def test_espeak_ng_pho_for_mb_de1_reads_in_german_sampa(mbrola_exe, tmp_path):
    from festvis.phonesets import features

    pho = _espeak_pho(tmp_path, "Guten Tag. Pfeife, Zeit, schön, Bücher.")
    raw = read(pho)
    assert raw.format == "pho"
    utt = canonicalize(raw, unknown="error")  # detected, as for any .pho
    assert utt.phoneset == "mbrola_de"
    assert utt.end * 1000 == pytest.approx(_pho_total_ms(pho), abs=1.0)
    phones = [s.phone for s in utt.segments]
    assert all(features(p).kind in ("vowel", "consonant", "pause") for p in phones)
    speech = [p for p in phones if p != "_"]
    assert speech[:8] == ["g", "u:", "t", "@", "n", "t", "a:", "k"]  # Guten Tag
    for german in ("pf", "ts", "aI", "S", "2:", "y:", "C"):  # affricates, diphthong, umlauts
        assert german in speech
    assert any(s.pitch for s in utt.segments)  # espeak-ng's F0 targets come through
    mbrola.synthesize(pho, "de1", tmp_path / "espeak.wav")
    _check_wave_follows_pho(tmp_path / "espeak.wav", pho)


def test_festvis_segments_on_espeak_ng_pho(mbrola_exe, tmp_path, capsys):
    pho = _espeak_pho(tmp_path, "Guten Tag, wie geht es Ihnen?")
    assert main(["segments", str(pho)]) == 0
    out = capsys.readouterr().out
    assert "# format: pho" in out and "# phone set: mbrola_de" in out


def test_mbrola_and_festvis_agree_on_the_time_ratio_command(mbrola_exe, realdata, tmp_path):
    # ";; T=" stretches the phones after it, in MBROLA and in festvis's reader alike
    text = (realdata / "pho" / "mbrolav_de1_w7.pho").read_text(encoding="latin-1")
    pho = tmp_path / "slow.pho"
    pho.write_text(";; T=1.5\n" + text, encoding="latin-1")
    end = read(pho).end
    assert end == pytest.approx(1.5 * _pho_total_ms(pho) / 1000, abs=1e-6)
    rate, samples = _wave(mbrola.synthesize(pho, "de1", tmp_path / "slow.wav"))
    assert len(samples) / rate == pytest.approx(end, abs=LENGTH_TOLERANCE_S)
