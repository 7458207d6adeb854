"""The notes of ``curves``, ``render`` and ``say`` name the audio actually used, or none.

Reading a file uses no audio, so a recording found beside the input is a note only
where a command puts it on the soundtrack; ``curves`` says it uses none, ``render
--mbrola`` names MBROLA's speech, ``render --audio`` the file given, ``say`` the
espeak-ng speech, and frames or a GIF say that they carry no sound.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import require_tool
from scipy.io import wavfile

from festvis.cli import main
from festvis.commands._render import audio_note
from festvis.readers import read
from festvis.render.probe import probe

DATA = "tests/data/mama.pho"
TINY = ["--size", "32x24", "--fps", "5"]


def tone(path, seconds: float, rate: int = 16000):
    t = np.arange(round(seconds * rate)) / rate
    wavfile.write(path, rate, (0.3 * np.sin(2 * np.pi * 200 * t) * 32767).astype(np.int16))
    return path


@pytest.fixture
def pho_with_wav(tmp_path):
    """mama.pho with a recording mama.wav beside it."""
    pho = tmp_path / "mama.pho"
    shutil.copy(DATA, pho)
    tone(tmp_path / "mama.wav", read(pho).end, rate=22050)  # MBROLA's de1 speaks at 16 kHz
    return pho


def notes(err: str) -> list[str]:
    return [ln.removeprefix("festvis: note: ") for ln in err.splitlines()
            if ln.startswith("festvis: note: ")]


def audio_notes(err: str) -> list[str]:
    return [n for n in notes(err) if n.startswith("audio")]


def test_audio_note_wording():
    assert audio_note("a.wav", "a.wav (--audio)", "video") == "audio: a.wav (--audio)"
    assert audio_note(None, "--silent", "video") == "audio: none (--silent)"
    assert audio_note("a.wav", "", "gif") == ("audio: none (GIF output has no sound track; "
                                              "a.wav not used)")


def test_reading_adds_no_audio_note(pho_with_wav):
    utt = read(pho_with_wav)
    assert utt.audio == pho_with_wav.with_suffix(".wav")  # still found, for the commands
    assert not any("audio" in n for n in utt.notes)


def test_curves_says_it_uses_no_audio(pho_with_wav, tmp_path, capsys):
    assert main(["curves", str(pho_with_wav), "-o", str(tmp_path / "c.csv")]) == 0
    err = capsys.readouterr().err
    assert audio_notes(err) == ["audio: none (curves come from the segment times; mama.wav "
                                "beside the input not read)"]
    assert "found beside" not in err


def test_render_uses_the_recording_beside_the_input(pho_with_wav, tmp_path, capsys):
    out = tmp_path / "v.mp4"
    assert main(["render", str(pho_with_wav), "-o", str(out), *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == ["audio: mama.wav (found beside the input)"]
    assert probe(out).codecs("audio") == ["aac"]


def test_render_audio_option_is_named(pho_with_wav, tmp_path, capsys):
    other = tone(tmp_path / "other.wav", read(pho_with_wav).end)
    out = tmp_path / "v.mp4"
    assert main(["render", str(pho_with_wav), "--audio", str(other), "-o", str(out),
                 *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == [
        f"audio: {other} (--audio; mama.wav beside the input not used)"]


def test_render_silent_and_without_audio(pho_with_wav, tmp_path, capsys):
    out = tmp_path / "v.mp4"
    assert main(["render", str(pho_with_wav), "--silent", "-o", str(out), *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == [
        "audio: none (--silent; mama.wav beside the input not used)"]
    assert probe(out).codecs("audio") == []
    lone = tmp_path / "lone" / "mama.pho"
    lone.parent.mkdir()
    shutil.copy(DATA, lone)
    assert main(["render", str(lone), "-o", str(tmp_path / "w.mp4"), *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == [
        "audio: none (no --audio WAV given and none beside the input; --mbrola VOICE (de1, "
        "de2 ...) would speak this .pho: the video is silent)"]


def test_render_gif_says_it_has_no_sound(pho_with_wav, tmp_path, capsys):
    assert main(["render", str(pho_with_wav), "-o", str(tmp_path / "v.gif"), *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == [
        "audio: none (GIF output has no sound track; mama.wav (found beside the input) "
        "not used)"]


def test_render_mbrola_names_mbrolas_speech(pho_with_wav, tmp_path, capsys):
    require_tool("mbrola", "the MBROLA synthesizer (apt: mbrola mbrola-de1)")
    out = tmp_path / "v.mp4"
    assert main(["render", str(pho_with_wav), "--mbrola", "de1", "-o", str(out), *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == [
        f"audio: MBROLA voice de1 speaking {pho_with_wav}; mama.wav beside the input not used"]
    assert probe(out).audio_rate == 16000  # MBROLA's de1 wave, not the 22.05 kHz recording


def test_say_names_the_espeak_speech(tmp_path, capsys):
    out = tmp_path / "ja.mp4"
    assert main(["say", "Ja.", "-o", str(out), *TINY]) == 0
    assert audio_notes(capsys.readouterr().err) == ["audio: espeak-ng speech (voice de)"]
    assert probe(out).codecs("audio") == ["aac"]
