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
    time_ratio, freq_ratio = 1.0, 1.0
    flushes = 0
    for lineno, line in enumerate(text.lines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith(";;"):
            cmd = _COMMAND.match(stripped[2:])
            if cmd and cmd.group(1).upper() in ("T", "F"):
                value = parse_number(cmd.group(2), f"ratio after {cmd.group(1)}=", file=src,
                                     line=lineno)
                if value <= 0:
                    raise InputError(f"{cmd.group(1)}= ratio must be positive", file=src,
                                     line=lineno)
                if cmd.group(1).upper() == "T":
                    time_ratio = value
                else:
                    freq_ratio = value
                notes.append(f"MBROLA command {stripped[2:].strip()!r} (line {lineno}) applied")
            continue
        if stripped.startswith(";"):
            continue
        if stripped.startswith("#"):
            flushes += 1
            continue
        body = stripped.split(";", 1)[0]
        pairs: list[tuple[str, str]] = []
        if "(" in body:
            pairs = _PAREN.findall(body)
            rest = _PAREN.sub(" ", body)
            if "(" in rest or ")" in rest:
                raise InputError("malformed pitch pair; expected (position,f0)", file=src,
                                 line=lineno)
            tokens = rest.split()
        else:
            tokens = body.split()
        if len(tokens) < 2:
            raise InputError(f"expected 'phone duration_ms [position f0]...', found "
                             f"{stripped[:40]!r}", file=src, line=lineno)
        phone, dur_tok, *values = tokens
        duration = parse_number(dur_tok, "duration in ms", file=src, line=lineno) * time_ratio
        if duration < 0:
            raise InputError(f"negative duration {dur_tok} ms for {phone!r}", file=src,
                             line=lineno)
        if len(values) % 2:
            raise InputError("pitch values must come in pairs (position in %, f0 in Hz)",
                             file=src, line=lineno)
        pairs = [(values[i], values[i + 1]) for i in range(0, len(values), 2)] + pairs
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
        start = t
        t = t + duration / 1000.0
        raw.append(RawSegment(phone, start, t, lineno, tuple(pitch)))
    if flushes:
        notes.append(f"{flushes} '#' flush line(s) read (output continues in time)")
    return build_utterance(raw, source=src, fmt=NAME, notes=notes)
