"""xlabel / ESPS label files, as Festival's ``utt.save.segs`` and EMU write them.

A header up to a line ``#`` (``separator ;``, ``nfields 1``, ``signal ...``,
``type``, ``color``, ``comment``, ``font`` ...), then one line per segment::

    end_time  color_or_number  label [; field ...]

giving only the *end* time in seconds; each segment starts where the previous
ended (the first at 0). With a ``separator`` header the label is the text up to
the separator; further fields are ignored. A file without a header (starting
directly with ``#``) is what ``utt.save.segs`` writes.
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..segments import Utterance
from ._text import Text
from .validate import RawSegment, build_utterance

NAME = "festival-segs"
HEADER_KEYS = frozenset({"signal", "type", "color", "colour", "comment", "font", "separator",
                         "nfields", "file", "xlabel", "waves", "segment", "band", "max",
                         "min", "name", "version", "labelset"})


def header_end(lines: list[str]) -> int | None:
    """Index of the ``#`` line that ends an xlabel header, or ``None``."""
    for i, line in enumerate(lines[:200]):
        s = line.strip()
        if s == "#":
            return i
        if not s:
            continue
        key = s.split()[0].lower()
        if key not in HEADER_KEYS:
            return None
    return None


def parse(text: Text, *, tier: str | None = None) -> Utterance:
    """Read an xlabel/ESPS label file (end times only).

    Raises
    ------
    InputError
        Without the ``#`` header end, or for a line that is not ``end color label``.
    """
    src = text.source
    lines = text.lines()
    end_idx = header_end(lines)
    if end_idx is None:
        raise InputError("not an xlabel/ESPS label file: no header ending in a line '#'",
                         file=src, line=1)
    separator = ";"
    nfields = 1
    for lineno, line in enumerate(lines[:end_idx], start=1):
        parts = line.split(None, 1)
        if not parts:
            continue
        if parts[0].lower() == "separator" and len(parts) == 2:
            separator = parts[1].strip() or ";"
        elif parts[0].lower() == "nfields" and len(parts) == 2:
            try:
                nfields = int(parts[1])
            except ValueError:
                raise InputError(f"nfields must be a whole number, not {parts[1]!r}",
                                 file=src, line=lineno) from None
            if nfields < 1:
                raise InputError("nfields must be at least 1", file=src, line=lineno)
    raw: list[RawSegment] = []
    prev = 0.0
    for lineno in range(end_idx + 2, len(lines) + 1):
        line = lines[lineno - 1]
        if not line.strip():
            continue
        parts = line.split(None, 2)
        try:
            end = float(parts[0])
        except ValueError:
            raise InputError(f"expected 'end_time color label', found {line.strip()[:40]!r}",
                             file=src, line=lineno) from None
        if not math.isfinite(end):
            raise InputError(f"end time {parts[0]!r} is not a finite number", file=src,
                             line=lineno)
        label = ""
        if len(parts) == 3:
            label = parts[2].split(separator, 1)[0].strip() if separator else parts[2].strip()
        if end < prev - 1e-6:
            raise InputError(f"time not increasing: {end:g} s after {prev:g} s", file=src,
                             line=lineno)
        raw.append(RawSegment(label, prev, end, lineno))
        prev = max(prev, end)
    return build_utterance(raw, source=src, fmt=NAME)
