"""MBROLA ``.pho`` files: ``phone duration_ms [position_% f0_Hz]...`` per line.

Also read: ``;`` comments, ``;;`` commands (``T=`` time ratio and ``F=``
frequency ratio are applied to the lines after them, as MBROLA does), ``#``
flush lines, blank lines, and the parenthesised pitch pairs ``(pos,f0)`` some
voices' examples use (de6/de7). Phone names are kept as written (de4's ``?a``,
de6's ``a_loud``); the phone set maps them.
"""

from __future__ import annotations

import re

from ..errors import InputError
from ..fields import parse_number
from ..segments import Utterance
from ._text import Text
from .validate import RawSegment, build_utterance

NAME = "pho"
_PAREN = re.compile(r"\(\s*([^,()\s]+)\s*,\s*([^,()\s]+)\s*\)")
_COMMAND = re.compile(r"^\s*([A-Za-z]+)\s*=\s*(\S+)")


def _ratio_command(stripped: str, src: str, lineno: int) -> tuple[str, float] | None:
    """A ``;; T=1.2`` or ``;; F=0.8`` command line: ``("T", 1.2)``; None for other comments."""
    cmd = _COMMAND.match(stripped[2:])
    if not (cmd and cmd.group(1).upper() in ("T", "F")):
        return None
    value = parse_number(cmd.group(2), f"ratio after {cmd.group(1)}=", file=src, line=lineno)
    if value <= 0:
        raise InputError(f"{cmd.group(1)}= ratio must be positive", file=src, line=lineno)
    return cmd.group(1).upper(), value


def _tokens(stripped: str, src: str, lineno: int) -> tuple[list[str], list[tuple[str, str]]]:
    """The words of a phone line, and its parenthesized ``(position,f0)`` pairs."""
    body = stripped.split(";", 1)[0]
    if "(" not in body:
        return body.split(), []
    pairs = _PAREN.findall(body)
    rest = _PAREN.sub(" ", body)
    if "(" in rest or ")" in rest:
        raise InputError("malformed pitch pair; expected (position,f0)", file=src, line=lineno)
    return rest.split(), pairs


def _pitch(pairs: list[tuple[str, str]], freq_ratio: float, src: str,
           lineno: int) -> tuple[tuple[float, float], ...]:
    """The ``(position %, f0 Hz)`` pairs of a line, checked, f0 scaled by ``F=``."""
    pitch = []
    for pos_tok, f0_tok in pairs:
        pos = parse_number(pos_tok, "pitch position in %", file=src, line=lineno)
        f0 = parse_number(f0_tok, "f0 in Hz", file=src, line=lineno)
        if not 0 <= pos <= 100:
            raise InputError(f"pitch position {pos_tok} is not between 0 and 100 %",
                             file=src, line=lineno)
        if f0 < 0:
            raise InputError(f"negative f0 {f0_tok} Hz", file=src, line=lineno)
        pitch.append((pos, f0 * freq_ratio))
    return tuple(pitch)


def _phone_line(stripped: str, ratios: dict[str, float], src: str,
                lineno: int) -> tuple[str, float, tuple[tuple[float, float], ...]]:
    """``phone duration_ms [position f0]...``: the phone, its duration (ms) and pitch."""
    tokens, pairs = _tokens(stripped, src, lineno)
    if len(tokens) < 2:
        raise InputError(f"expected 'phone duration_ms [position f0]...', found "
                         f"{stripped[:40]!r}", file=src, line=lineno)
    phone, dur_tok, *values = tokens
    duration = parse_number(dur_tok, "duration in ms", file=src, line=lineno) * ratios["T"]
    if duration < 0:
        raise InputError(f"negative duration {dur_tok} ms for {phone!r}", file=src,
                         line=lineno)
    if len(values) % 2:
        raise InputError("pitch values must come in pairs (position in %, f0 in Hz)",
                         file=src, line=lineno)
    pairs = [(values[i], values[i + 1]) for i in range(0, len(values), 2)] + pairs
    return phone, duration, _pitch(pairs, ratios["F"], src, lineno)


def parse(text: Text, *, tier: str | None = None) -> Utterance:
    """Read an MBROLA ``.pho`` file.

    Returns
    -------
    Utterance
        Segments with start/end in seconds from the cumulated durations and
        ``pitch`` as ``(position %, f0 Hz)`` pairs.

    Raises
    ------
    InputError
        For a line that is not ``phone duration [pos f0]...``.
    """
    src = text.source
    raw: list[RawSegment] = []
    notes: list[str] = []
    t = 0.0
    ratios = {"T": 1.0, "F": 1.0}  # MBROLA's time and frequency ratios (;; T= / ;; F=)
    flushes = 0
    for lineno, line in enumerate(text.lines(), start=1):
        stripped = line.strip()
        if stripped.startswith(";;"):
            command = _ratio_command(stripped, src, lineno)
            if command is not None:
                ratios[command[0]] = command[1]
                notes.append(f"MBROLA command {stripped[2:].strip()!r} (line {lineno}) applied")
        elif stripped.startswith("#"):
            flushes += 1
        elif stripped and not stripped.startswith(";"):
            phone, duration, pitch = _phone_line(stripped, ratios, src, lineno)
            start = t
            t = t + duration / 1000.0
            raw.append(RawSegment(phone, start, t, lineno, pitch))
    if flushes:
        notes.append(f"{flushes} '#' flush line(s) read (output continues in time)")
    return build_utterance(raw, source=src, fmt=NAME, notes=notes)
