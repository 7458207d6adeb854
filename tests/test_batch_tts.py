"""The built-in TTS as a batch runs it: each text from a fresh espeak-ng state."""

from __future__ import annotations

import pytest

from festvis.batch import tts_process
from festvis.errors import UsageError


def test_same_text_same_bytes_whatever_came_before(tmp_path):
    tts_process._cache.clear()
    utt1, first = tts_process.synthesize_isolated("Mama", tmp_path / "a.wav")
    tts_process._cache.clear()
    tts_process.synthesize_isolated("Guten Tag, wie geht es Ihnen?", tmp_path / "b.wav")
    _, again = tts_process.synthesize_isolated("Mama", tmp_path / "c.wav")  # a new process
    assert first.read_bytes() == again.read_bytes()
    _, cached = tts_process.synthesize_isolated("Mama", tmp_path / "d.wav")  # from the cache
    assert cached.read_bytes() == first.read_bytes()
    assert utt1.phoneset == "espeak_de" and utt1.audio == first
    assert [s.label for s in utt1.segments] and utt1.segments[-1].end > 0.3


def test_utterance_round_trip(tmp_path):
    utt, _ = tts_process.synthesize_isolated("Oma", tmp_path / "x.wav")
    back = tts_process.utterance_from_dict(tts_process.utterance_to_dict(utt))
    assert back == utt


def test_errors_come_back_with_their_class(tmp_path):
    with pytest.raises(UsageError, match="empty"):
        tts_process.synthesize_isolated("   ", tmp_path / "x.wav")
