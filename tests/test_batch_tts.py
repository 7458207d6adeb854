"""The built-in TTS as a batch runs it: same text, same bytes, whatever came before."""

from __future__ import annotations

import pytest

from festvis.batch import tts_cache
from festvis.errors import UsageError


def test_same_text_same_bytes_whatever_came_before(tmp_path):
    tts_cache._cache.clear()
    utt1, first = tts_cache.synthesize_cached("Mama", tmp_path / "a.wav")
    tts_cache._cache.clear()
    tts_cache.synthesize_cached("Guten Tag, wie geht es Ihnen?", tmp_path / "b.wav")
    _, again = tts_cache.synthesize_cached("Mama", tmp_path / "c.wav")  # synthesized again
    assert first.read_bytes() == again.read_bytes()
    utt3, cached = tts_cache.synthesize_cached("Mama", tmp_path / "d.wav")  # from the cache
    assert cached.read_bytes() == first.read_bytes()
    assert utt1.phoneset == "espeak_de" and utt1.audio == first and utt3.audio == cached
    assert utt3.segments == utt1.segments
    assert [s.label for s in utt1.segments] and utt1.segments[-1].end > 0.3


def test_errors_come_back_with_their_class(tmp_path):
    with pytest.raises(UsageError, match="empty"):
        tts_cache.synthesize_cached("   ", tmp_path / "x.wav")
