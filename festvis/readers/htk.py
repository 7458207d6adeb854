"""HTK label files: ``start end label [score] [more...]`` with times in 100 ns units.

Also read: HTS full-context labels (``a^b-c+d=e@...``: the centre phone ``c`` is
the label; state-level lines ``...[2]`` of one phone are merged), triphones
(``a-b+c``), and Audacity-style label tracks whose times have a decimal point
(seconds). A master label file (``#!MLF!#``) holds several utterances and is
refused with advice.
"""

from __future__ import annotations

import math
import re

from ..errors import InputError
from ..segments import Utterance
from ._text import Text
from .validate import RawSegment, build_utterance

NAME = "htk"
HTK_UNIT_S = 1e-7
_LINE = re.compile(r"^\s*(\S+)\s+(\S+)\s+(\S+)(?:\s+(.*))?$")
_QUINPHONE = re.compile(r"^[^\^]*\^[^-]*-([^+]+)\+")
_TRIPHONE = re.compile(r"^[^-+]+-([^+]+)\+")
_STATE = re.compile(r"\[\d+\]$")


def centre_phone(label: str) -> str:
    """The centre phone of an HTS full-context or HTK triphone label; else the label."""
    m = _QUINPHONE.match(label) or _TRIPHONE.match(label)
    return m.group(1) if m else label


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def parse(text: Text, *, tier: str | None = None) -> Utterance:
    """Read an HTK label file.

    Raises
    ------
    InputError
        For a line that is not ``start end label``, or for an MLF.
    """
    src = text.source
    lines = text.lines()
    if lines and lines[0].strip().startswith("#!MLF!#"):
        raise InputError("this is an HTK master label file (#!MLF!#) with several utterances; "
                         "split it into one .lab file per utterance", file=src, line=1)
    rows: list[tuple[int, str, str, str]] = []
    for lineno, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if s == "///":
            break  # alternative label levels follow: keep the first
        if s == ".":
            continue
        m = _LINE.match(line)
        if not m or not (_is_number(m.group(1)) and _is_number(m.group(2))):
            raise InputError(f"expected 'start end label' (HTK, 100 ns units), found "
                             f"{s[:40]!r}", file=src, line=lineno)
        rows.append((lineno, m.group(1), m.group(2), m.group(3)))
    seconds = any("." in r[1] or "." in r[2] or "e" in (r[1] + r[2]).lower() for r in rows)
    unit = 1.0 if seconds else HTK_UNIT_S
    notes = ["times have a decimal point: read as seconds, not HTK 100 ns units"] \
        if seconds and rows else []
    raw: list[RawSegment] = []
    full_context = False
    last_full: str | None = None
    for lineno, a, b, label in rows:
        start, end = float(a) * unit, float(b) * unit
        if not (math.isfinite(start) and math.isfinite(end)):
            raise InputError("times must be finite numbers", file=src, line=lineno)
        base = _STATE.sub("", label)
        phone = centre_phone(base)
        if phone != base:
            full_context = True
        if _STATE.search(label) and base == last_full and raw:
            prev = raw[-1]
            if abs(prev.end - start) < 1e-6:
                raw[-1] = RawSegment(prev.label, prev.start, end, prev.line)
                continue
        last_full = base
        raw.append(RawSegment(phone, start, end, lineno))
    if full_context:
        notes.append("full-context (HTS) labels: the centre phone of each is used")
    return build_utterance(raw, source=src, fmt=NAME, notes=notes)
