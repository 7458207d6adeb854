"""The built-in German front end: text -> timed phones + speech, through espeak-ng.

festvis needs no system package for this: the PyPI wheel ``espeakng-loader`` ships
the espeak-ng shared library and its data, and :mod:`festvis.tts._espeak_lib` drives
the library through ctypes (its C API ``speak_lib.h``), in a fresh worker process for
each synthesis so that the same text always gives the same audio:

1. ``espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, <data path>,
   espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT)``, with the wheel's
   data directory given explicitly;
2. ``espeak_SetVoiceByName(voice)`` and ``espeak_SetSynthCallback(callback)``;
3. ``espeak_Synth(text, ..., espeakCHARS_UTF8 | espeakENDPAUSE)``: the callback
   receives the 16-bit mono samples and the events, among them one phoneme event per
   phone with its position in the audio (ms) and its name (espeak-ng's mnemonic, e.g.
   ``'u:``, ``aI``, ``_:``).

:func:`events_to_segments` turns the phoneme events into contiguous segments (each
phone lasts until the next one starts; zero-length markers are dropped; adjacent
pauses merge); the labels are espeak-ng's names, so the utterance's phone set is
``espeak_de`` (``lexicon/espeak_de.toml``), which maps them onto German SAMPA. Where
espeak-ng switches to its English table for an English word (between ``(en)`` and
``(de)`` events) the phones are labelled ``en:NAME``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ToolError, UsageError
from ..segments import Segment, Utterance, Word
from ..wav import write_wav

PHONESET = "espeak_de"

#: Longest text synthesized in one call, in characters (a guard against runaway input).
MAX_TEXT_CHARS = 100_000
#: Seconds a synthesis may take before it is given up.
TIMEOUT_S = 600.0


@dataclass(frozen=True)
class PhonemeEvent:
    """One phoneme event: espeak-ng's name and where it starts.

    Attributes
    ----------
    name
        The phoneme mnemonic with its stress mark (``"'u:"``), or a language switch
        marker (``"(en)"``).
    time
        Start in the audio, seconds (espeak-ng reports whole milliseconds).
    text_position
        1-based character position in the text of the word it belongs to.
    """

    name: str
    time: float
    text_position: int


@dataclass(frozen=True)
class WordEvent:
    """A word event: its character span in the text and its start in seconds."""

    text_position: int
    length: int
    time: float


@dataclass(frozen=True)
class Synthesis:
    """What espeak-ng produced for a text.

    Attributes
    ----------
    samples
        (N,) int16 mono speech.
    rate
        Sample rate in Hz (22050 for espeak-ng's voices).
    phonemes, words
        The events, in order.
    """

    samples: np.ndarray
    rate: int
    phonemes: list[PhonemeEvent]
    words: list[WordEvent]

    @property
    def duration(self) -> float:
        """Length of the audio in seconds."""
        return len(self.samples) / self.rate


def synthesize_events(text: str, voice: str = "de", *, rate_wpm: int | None = None,
                      pitch: int | None = None) -> Synthesis:
    """Speak ``text`` with espeak-ng; return the audio and the phoneme and word events.

    Parameters
    ----------
    text
        The text (UTF-8; German for the ``de`` voice).
    voice
        An espeak-ng voice name: ``de``, or a variant such as ``de+f3`` or ``de+m2``.
    rate_wpm
        Speaking rate in words per minute (espeak-ng's default 175; 80..450).
    pitch
        Base pitch 0..100 (default 50).

    Raises
    ------
    UsageError
        For empty text, an unknown voice or out-of-range settings.
    ToolError
        If the espeak-ng library cannot be loaded or fails.
    """
    if not text or not text.strip():
        raise UsageError("nothing to say: the text is empty")
    if len(text) > MAX_TEXT_CHARS:
        raise UsageError(f"text too long ({len(text)} characters, at most {MAX_TEXT_CHARS})")
    if rate_wpm is not None and not 80 <= rate_wpm <= 450:
        raise UsageError(f"speaking rate must be 80..450 words per minute, got {rate_wpm}")
    if pitch is not None and not 0 <= pitch <= 100:
        raise UsageError(f"pitch must be 0..100, got {pitch}")
    request = {"text": text, "voice": voice, "rate": 175 if rate_wpm is None else int(rate_wpm),
               "pitch": 50 if pitch is None else int(pitch)}
    header, audio = _run_worker(request)
    samples = np.frombuffer(audio, dtype="<i2").copy()
    if len(samples) == 0:
        raise ToolError("espeak-ng produced no audio for the text")
    phonemes = [PhonemeEvent(str(name), ms / 1000.0, int(pos))
                for name, ms, pos in header["phonemes"]]
    words = [WordEvent(int(pos), int(length), ms / 1000.0)
             for pos, length, ms in header["words"]]
    return Synthesis(samples=samples, rate=int(header["rate"]), phonemes=phonemes, words=words)


def _run_worker(request: dict) -> tuple[dict, bytes]:
    """Synthesize in a fresh process (see :mod:`festvis.tts._espeak_lib` for why): a
    child of this process's espeak-ng server (:mod:`festvis.tts._espeak_server`), or,
    where there is none, a one-shot worker started by path in isolated mode. Either
    needs nothing but the standard library and the paths of espeak-ng, looked up here."""
    from . import _espeak_lib, _espeak_server

    try:
        library, data = _espeak_lib.loader_paths()
    except _espeak_lib.EspeakError as exc:
        raise ToolError(str(exc)) from None
    body = json.dumps({**request, "library": library, "data": data}).encode("utf-8")
    answer = _espeak_server.ask(body, TIMEOUT_S)
    if answer is not None:
        return _parse_reply(answer, "")
    cmd = [sys.executable, "-I", "-S", str(Path(_espeak_lib.__file__).resolve())]
    try:
        proc = subprocess.run(cmd, input=body, capture_output=True, timeout=TIMEOUT_S,
                              check=False)
    except subprocess.TimeoutExpired:
        raise ToolError(f"espeak-ng took longer than {TIMEOUT_S:.0f} s") from None
    except OSError as exc:
        raise ToolError(f"cannot start the espeak-ng worker ({exc})") from None
    detail = proc.stderr.decode(errors="replace").strip().splitlines()
    return _parse_reply(proc.stdout, detail[-1] if detail else
                        f"exit status {proc.returncode}")


def _parse_reply(answer: bytes, detail: str) -> tuple[dict, bytes]:
    """(header, raw samples) of a worker's reply; ``detail`` says why a garbled one is."""
    line, _, audio = answer.partition(b"\n")
    try:
        header = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ToolError("espeak-ng worker failed" + (f": {detail}" if detail else "")) \
            from None
    if not header.get("ok"):
        cls = UsageError if header.get("kind") == "usage" else ToolError
        raise cls(header.get("message", "espeak-ng failed"))
    if len(audio) != 2 * header["n_samples"]:
        raise ToolError("espeak-ng worker returned truncated audio")
    return header, audio


def _is_marker(name: str) -> bool:
    """Language switch markers such as ``(en)`` / ``(de)``."""
    return name.startswith("(") and name.endswith(")")


def _timed_labels(phonemes: list[PhonemeEvent], duration: float,
                  base_language: str) -> list[tuple[str, float, int]]:
    """(label, start s, text position) per phoneme event, language prefixes applied."""
    out: list[tuple[str, float, int]] = []
    language = base_language
    for ev in phonemes:
        if _is_marker(ev.name):
            language = ev.name[1:-1] or base_language
            continue
        label = ev.name if language == base_language else f"{language}:{ev.name}"
        out.append((label, min(max(ev.time, 0.0), duration), ev.text_position))
    return out


def _build(phonemes: list[PhonemeEvent], duration: float, pauses: frozenset[str] | None,
           base_language: str) -> list[tuple[Segment, int]]:
    if pauses is None:
        from ..phonesets import load_phoneset

        pauses = load_phoneset(PHONESET).pause
    starts = _timed_labels(phonemes, duration, base_language)
    built: list[tuple[Segment, int]] = []
    first = starts[0][1] if starts else duration
    if first > 0.0:
        built.append((Segment("_", 0.0, first), 0))
    for i, (label, start, text_pos) in enumerate(starts):
        end = starts[i + 1][1] if i + 1 < len(starts) else duration
        if end <= start:
            continue  # zero-length: a word-boundary or language marker, not a phone
        is_pause = label in pauses
        if built and is_pause and built[-1][0].label == "_":
            prev = built[-1][0]
            built[-1] = (Segment("_", prev.start, end), 0)
            continue
        built.append((Segment("_" if is_pause else label, start, end), 0 if is_pause
                      else text_pos))
    if built and built[-1][0].end < duration:
        last, pos = built[-1]
        built[-1] = (Segment(last.label, last.start, duration), pos)
    return built


def events_to_segments(phonemes: list[PhonemeEvent], duration: float, *,
                       pauses: frozenset[str] | None = None,
                       base_language: str = "de") -> list[Segment]:
    """Turn phoneme events into contiguous segments covering 0 .. ``duration`` seconds.

    Each phone lasts from its event to the next event (the last one to the end of the
    audio); silence before the first phone is a pause ``"_"``; zero-length events
    (espeak-ng's word-boundary markers ``_|``, language switches) are dropped;
    adjacent pauses are merged into one ``"_"``. Phones inside a ``(xx)`` ... ``(de)``
    language switch are labelled ``xx:NAME``.

    Parameters
    ----------
    phonemes
        The events in audio order.
    duration
        Length of the audio in seconds.
    pauses
        Labels that are pauses (default: those of the ``espeak_de`` phone set).
    base_language
        The voice's language (no prefix).
    """
    return [seg for seg, _ in _build(phonemes, duration, pauses, base_language)]


def events_to_words(text: str, phonemes: list[PhonemeEvent], words: list[WordEvent],
                    duration: float, *, pauses: frozenset[str] | None = None,
                    base_language: str = "de") -> list[Word]:
    """Word spans: from the first to the end of the last phone espeak-ng gave the word.

    Phones belong to a word through the text position espeak-ng reports with each
    phoneme event; a word without phones of its own (a number read out as part of
    the next word, say) is left out.
    """
    built = _build(phonemes, duration, pauses, base_language)
    # espeak-ng reads a number as several words inside one text span: merge them
    merged: list[tuple[int, int, list[int]]] = []  # (begin, end, text positions)
    for w in sorted(words, key=lambda w: w.text_position):
        begin, end = w.text_position, w.text_position + max(w.length, 1)
        if merged and begin < merged[-1][1]:
            b0, e0, positions = merged[-1]
            merged[-1] = (b0, max(e0, end), [*positions, w.text_position])
        else:
            merged.append((begin, end, [w.text_position]))
    out: list[Word] = []
    for begin, end, positions in merged:
        spans = [seg for seg, pos in built if pos in positions]
        word_text = text[max(begin - 1, 0):end - 1].strip()
        if spans and word_text:
            out.append(Word(word_text, spans[0].start, spans[-1].end))
    return out


def synthesize(text: str, voice: str = "de", *, wav_out: str | os.PathLike[str] | None = None,
               rate_wpm: int | None = None, pitch: int | None = None) -> tuple[Utterance, Path]:
    """German text to timed phones and speech.

    Parameters
    ----------
    text
        What to say.
    voice
        espeak-ng voice (``de``, ``de+f3`` ...).
    wav_out
        Where to write the speech (16-bit mono WAV). Default: a new temporary file,
        which the caller should delete when done.
    rate_wpm, pitch
        See :func:`synthesize_events`.

    Returns
    -------
    (Utterance, Path)
        The segments (labels are espeak-ng names, ``phoneset="espeak_de"``; pass the
        utterance to :func:`festvis.phonesets.canonicalize`), with words and
        ``audio`` set to the WAV path; and that path.
    """
    result = synthesize_events(text, voice, rate_wpm=rate_wpm, pitch=pitch)
    language = voice.split("+")[0].split("-")[0] or "de"
    segments = events_to_segments(result.phonemes, result.duration, base_language=language)
    words = events_to_words(text, result.phonemes, result.words, result.duration,
                            base_language=language)
    if wav_out is None:
        fd, name = tempfile.mkstemp(prefix="festvis-espeak-", suffix=".wav")
        os.close(fd)
        wav_out = name
    wav_path = write_wav(wav_out, result.samples, result.rate)
    notes = [f"espeak-ng voice {voice!r}: {len(segments)} segments, "
             f"{result.duration:.3f} s of speech at {result.rate} Hz"]
    utt = Utterance(segments=segments, phoneset=PHONESET, source="<text>", format="espeak",
                    words=words, audio=wav_path, notes=notes)
    return utt, wav_path
