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


def test_a_batch_in_this_process_ends_its_espeak_server(tmp_path, monkeypatch):
    """Items made here start the espeak-ng server (a synthesis costs a fork, not an
    interpreter); the batch ends it when done, so no helper process outlives it and its
    CPU time is counted as the batch's."""
    from festvis.batch import run_batch
    from festvis.tts import _espeak_server

    manifest = tmp_path / "m.csv"
    manifest.write_text("id,input,condition,size\nx,Mama ruft,av,64x48\n", encoding="utf-8")
    seen = []
    real = _espeak_server.ask

    def spy(body, timeout):
        answer = real(body, timeout)
        seen.append(_espeak_server._SERVER.proc)
        return answer

    tts_cache._cache.clear()
    monkeypatch.setattr(_espeak_server, "ask", spy)
    report = run_batch(manifest, tmp_path / "out", jobs=1, quiet=True)
    assert report.count("made") == 1
    assert seen and seen[0] is not None  # the item's synthesis went to the server
    assert seen[0].poll() is not None and _espeak_server._SERVER.proc is None
