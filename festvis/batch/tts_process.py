"""The built-in TTS in a fresh process, so that every synthesis starts from the same state.

espeak-ng keeps state across syntheses in one process (its pitch "flutter" runs on
a global counter that is never reset), so the same text synthesized second in a
process gives slightly different samples (and a length a few samples off) from the
same text synthesized first. A batch must not depend on which items a worker made
before, so each text is synthesized as the first thing a new interpreter does:
``python -m festvis.batch.tts_process`` reads ``{"text", "voice", "wav"}`` as JSON on
standard input, writes the WAV and prints the utterance as JSON.

This uses :mod:`subprocess`, not :mod:`multiprocessing`, so it also works inside
daemonic workers (Dask's). Since the result is then a pure function of the text and
voice, each process keeps the last :data:`CACHE_SIZE` results: a sentence used in
several conditions of a batch is synthesized once per worker.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

from .. import errors
from ..segments import Segment, Utterance, Word


def utterance_to_dict(utt: Utterance) -> dict[str, Any]:
    """An utterance as plain JSON data."""
    return {
        "segments": [[s.label, s.start, s.end, s.phone, [list(p) for p in s.pitch], s.line]
                     for s in utt.segments],
        "phoneset": utt.phoneset, "source": utt.source, "format": utt.format,
        "words": [[w.text, w.start, w.end] for w in utt.words],
        "audio": None if utt.audio is None else str(utt.audio), "notes": list(utt.notes),
    }


def utterance_from_dict(data: dict[str, Any]) -> Utterance:
    """Inverse of :func:`utterance_to_dict`."""
    segments = [Segment(label, start, end, phone, tuple(tuple(p) for p in pitch), line)
                for label, start, end, phone, pitch, line in data["segments"]]
    return Utterance(segments=segments, phoneset=data["phoneset"], source=data["source"],
                     format=data["format"], words=[Word(*w) for w in data["words"]],
                     audio=None if data["audio"] is None else Path(data["audio"]),
                     notes=list(data["notes"]))


#: Results kept per process: (text, voice) -> (utterance as JSON data, WAV bytes).
CACHE_SIZE = 64
_cache: OrderedDict[tuple[str, str], tuple[dict[str, Any], bytes]] = OrderedDict()
_cache_lock = threading.Lock()  # Dask workers run items in threads


def synthesize_isolated(text: str, wav_out: Path, voice: str = "de") -> tuple[Utterance, Path]:
    """:func:`festvis.tts.espeak.synthesize` run in a new Python process (or cached).

    Returns the utterance (its ``audio`` is ``wav_out``) and ``wav_out``.

    Raises
    ------
    FestvisError
        The error the synthesis raised (same class and message).
    ToolError
        If the child process fails otherwise.
    """
    wav_out = Path(wav_out)
    key = (text, voice)
    with _cache_lock:
        hit = _cache.get(key)
        if hit is not None:
            _cache.move_to_end(key)
    if hit is not None:
        data, wav_bytes = hit
        wav_out.write_bytes(wav_bytes)
        return utterance_from_dict({**data, "audio": str(wav_out)}), wav_out
    request = json.dumps({"text": text, "voice": voice, "wav": str(wav_out)})
    proc = subprocess.run([sys.executable, "-m", "festvis.batch.tts_process"], input=request,
                          capture_output=True, text=True, encoding="utf-8", check=False)
    try:
        reply = json.loads(proc.stdout)
    except ValueError:
        tail = (proc.stderr or "").strip().splitlines()[-1:] or ["no output"]
        raise errors.ToolError(f"the espeak-ng process failed (exit status {proc.returncode}): "
                               f"{tail[0]}") from None
    if "error" in reply:
        cls = getattr(errors, reply["kind"], errors.ToolError)
        if not (isinstance(cls, type) and issubclass(cls, errors.FestvisError)):
            cls = errors.ToolError
        raise cls(reply["error"])
    with _cache_lock:
        _cache[key] = (reply["utterance"], wav_out.read_bytes())
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    return utterance_from_dict({**reply["utterance"], "audio": str(wav_out)}), wav_out


def _main() -> int:
    from ..tts import espeak

    request = json.loads(sys.stdin.read())
    try:
        utt, _ = espeak.synthesize(request["text"], request["voice"],
                                   wav_out=request["wav"])
    except errors.FestvisError as exc:
        print(json.dumps({"error": exc.message, "kind": type(exc).__name__}))
        return 0
    print(json.dumps({"utterance": utterance_to_dict(utt)}))
    return 0


if __name__ == "__main__":
    sys.exit(_main())
