"""Checking a reader's raw segments and making them a contiguous utterance.

Every reader produces :class:`RawSegment` objects (label, times in seconds,
source line) and passes them through :func:`build_utterance`, which

- refuses times that are not finite, negative, not increasing, overlapping, or
  absurdly long (:class:`InputError` with file and line);
- turns gaps between segments (and before the first one) into explicit pause
  segments, and says so in the notes;
- keeps zero-length phones and lists them in the notes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import InputError
from ..segments import PAUSE, Segment, Utterance, Word

#: Times closer than this (seconds) are the same time (label files print 6 digits).
TOLERANCE_S = 1e-6
#: Longest plausible single segment, in seconds (an hour).
MAX_SEGMENT_S = 3600.0
#: Latest plausible time in a segmentation, in seconds (a day).
MAX_TIME_S = 86400.0


@dataclass(frozen=True)
class RawSegment:
    """A segment as read, before validation (times in seconds)."""

    label: str
    start: float
    end: float
    line: int | None = None
    pitch: tuple[tuple[float, float], ...] = ()


def check_time(value: float, source: str, line: int | None, what: str = "time") -> float:
    """Return ``value`` if it is a finite, non-negative, plausible time in seconds."""
    if not math.isfinite(value):
        raise InputError(f"{what} {value!r} is not a finite number", file=source, line=line)
    if value < 0:
        raise InputError(f"negative {what} {value:g} s", file=source, line=line)
    if value > MAX_TIME_S:
        raise InputError(f"absurd {what} {value:g} s (more than a day); wrong time unit?",
                         file=source, line=line)
    return value


def build_utterance(raw: Sequence[RawSegment], *, source: str, fmt: str,
                    words: Sequence[Word] = (), notes: Sequence[str] = (),
                    phoneset: str | None = None) -> Utterance:
    """Validate raw segments and return a contiguous :class:`Utterance`.

    Parameters
    ----------
    raw
        Segments in source order.
    source, fmt
        File name and format name, for messages and for the utterance.
    words, notes, phoneset
        Passed on to the utterance (notes are extended).

    Raises
    ------
    InputError
        For an empty segmentation, invalid times, segments out of order or
        overlapping, or an absurd duration; the message names the line.
    """
    if not raw:
        raise InputError(f"no segments found (read as {fmt})", file=source)
    notes = list(notes)
    segments: list[Segment] = []
    zero: list[str] = []
    gaps = 0
    prev_end = 0.0
    prev_line: int | None = None
    for r in raw:
        start = check_time(r.start, source, r.line, "start time")
        end = check_time(r.end, source, r.line, "end time")
        if end < start - TOLERANCE_S:
            raise InputError(f"segment {r.label!r} ends ({end:g} s) before it starts "
                             f"({start:g} s): negative duration", file=source, line=r.line)
        end = max(end, start)
        if end - start > MAX_SEGMENT_S:
            raise InputError(f"segment {r.label!r} lasts {end - start:g} s (more than an "
                             f"hour); wrong time unit?", file=source, line=r.line)
        if start < prev_end - TOLERANCE_S:
            after = f" (line {prev_line})" if prev_line is not None else ""
            raise InputError(f"segment {r.label!r} starts at {start:g} s, before the previous "
                             f"segment{after} ends at {prev_end:g} s: times must not decrease "
                             f"and segments must not overlap", file=source, line=r.line)
        if start > prev_end + TOLERANCE_S:
            segments.append(Segment("", prev_end, start, phone=PAUSE, line=None))
            gaps += 1
        else:
            start = prev_end
        end = max(end, start)
        if end - start <= TOLERANCE_S:
            zero.append(f"{r.label!r}" + (f" at line {r.line}" if r.line is not None else ""))
        segments.append(Segment(r.label, start, end, pitch=r.pitch, line=r.line))
        prev_end, prev_line = end, r.line
    if gaps:
        notes.append(f"{gaps} gap(s) between segments filled with pauses")
    if zero:
        shown = ", ".join(zero[:10]) + (f" and {len(zero) - 10} more" if len(zero) > 10 else "")
        notes.append(f"{len(zero)} zero-length segment(s) kept: {shown}")
    return Utterance(segments=segments, phoneset=phoneset, source=source, format=fmt,
                     words=list(words), notes=notes)
