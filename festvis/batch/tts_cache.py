"""The built-in TTS as a batch uses it: deterministic, and each text made once per worker.

:func:`festvis.tts.espeak.synthesize` already runs espeak-ng in a fresh process for
every call (espeak-ng keeps state between syntheses in one process, so the same
text said second would differ by a few samples), so its result is a pure function
of the text and the voice. A sentence used in several conditions of a batch is
therefore synthesized once per worker process and copied from this cache after.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import replace
from pathlib import Path

from ..segments import Utterance

#: Results kept per process: (text, voice) -> (utterance, WAV bytes).
CACHE_SIZE = 64
_cache: OrderedDict[tuple[str, str], tuple[Utterance, bytes]] = OrderedDict()
_cache_lock = threading.Lock()  # Dask workers run items in threads


def synthesize_cached(text: str, wav_out: Path, voice: str = "de") -> tuple[Utterance, Path]:
    """Synthesize ``text`` into ``wav_out`` (or copy an earlier identical synthesis).

    Returns
    -------
    (Utterance, Path)
        The utterance, whose ``audio`` is ``wav_out``, and ``wav_out``.

    Raises
    ------
    FestvisError
        Whatever :func:`festvis.tts.espeak.synthesize` raises (e.g. for empty text).
    """
    from ..tts import espeak

    wav_out = Path(wav_out)
    key = (text, voice)
    with _cache_lock:
        hit = _cache.get(key)
        if hit is not None:
            _cache.move_to_end(key)
    if hit is not None:
        utt, wav_bytes = hit
        wav_out.write_bytes(wav_bytes)
        return replace(utt, audio=wav_out, notes=list(utt.notes)), wav_out
    utt, wav = espeak.synthesize(text, voice, wav_out=wav_out)
    with _cache_lock:
        _cache[key] = (replace(utt, notes=list(utt.notes)), Path(wav).read_bytes())
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    return replace(utt, audio=wav_out), wav_out
