"""A tokenizer for Praat's text file format, used to locate lines in TextGrids.

Praat reads its text files (long and short TextGrids alike) as a stream of
numbers, double-quoted strings (``""`` is an embedded quote) and ``<flags>``;
anything else is a comment, as is the rest of a line after ``!``. A word that
starts with a number is that number (``2.8s`` is 2.8), and a negative count is
zero, as in Praat. This module
reads TextGrids the same way and keeps each value's line number. The TextGrid
reader uses it to name lines in its messages, to catch negative times, and as a
fallback where praatio cannot parse a file that Praat accepts.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import InputError

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class Token:
    """A value in a Praat text file: ``kind`` is ``"num"``, ``"str"`` or ``"flag"``."""

    kind: str
    value: str
    line: int


#: Skips white space and words that cannot be values (in C), then takes one token:
#: a string, a comment, a word that may be a number or a flag, or a lone quote.
_SCAN = re.compile(r'(?:\s+|[^\s"!<\d.+\-][^\s"!]*)*'
                   r'("(?:[^"]|"")*"|![^\n]*|[^\s"!]+|"|$)')


def tokenize(text: str, source: str) -> list[Token]:
    """Split Praat text into tokens (numbers, strings, flags) with line numbers."""
    tokens: list[Token] = []
    line, last = 1, 0
    for m in _SCAN.finditer(text):
        word = m.group(1)
        if not word or word[0] == "!":
            continue
        first = word[0]
        pos = m.start(1)
        line += text.count("\n", last, pos)
        last = pos
        if first == '"':
            if len(word) == 1:
                raise InputError("unterminated string (a '\"' is missing)", file=source,
                                 line=line)
            tokens.append(Token("str", word[1:-1].replace('""', '"'), line))
        elif first == "<" and word.endswith(">"):
            tokens.append(Token("flag", word, line))
        else:
            num = _NUMBER.match(word)  # Praat reads the number at the start ("2.8s")
            if num:
                tokens.append(Token("num", num.group(0), line))
    return tokens


@dataclass(frozen=True)
class Entry:
    """One interval (``end`` is None for a point) with its line."""

    start: float
    end: float | None
    text: str
    line: int


@dataclass(frozen=True)
class Tier:
    """One tier as read: class, name, time domain, entries and header line."""

    tier_class: str
    name: str
    xmin: float
    xmax: float
    entries: tuple[Entry, ...]
    line: int


class _Stream:
    def __init__(self, tokens: list[Token], source: str) -> None:
        self.tokens, self.pos, self.source = tokens, 0, source

    def take(self, kind: str, what: str) -> Token:
        if self.pos >= len(self.tokens):
            last = self.tokens[-1].line if self.tokens else None
            raise InputError(f"TextGrid ends early: expected {what}", file=self.source,
                             line=last)
        tok = self.tokens[self.pos]
        if tok.kind != kind:
            raise InputError(f"expected {what}, found {tok.value!r}", file=self.source,
                             line=tok.line)
        self.pos += 1
        return tok

    def number(self, what: str) -> tuple[float, int]:
        tok = self.take("num", what)
        return float(tok.value), tok.line

    def count(self, what: str) -> int:
        value, line = self.number(what)
        if value < 0:
            return 0  # Praat reads a negative count as none
        if not value <= 10_000_000 or value != int(value):  # NaN and infinity included
            raise InputError(f"{what} must be a whole number, not {value:g}",
                             file=self.source, line=line)
        return int(value)


def parse_textgrid(text: str, source: str) -> list[Tier]:
    """Read a TextGrid (long or short text format) into tiers with line numbers.

    Raises
    ------
    InputError
        If the text is not a TextGrid, ends early, or has a value of the wrong kind.
    """
    s = _Stream(tokenize(text, source), source)
    file_type = s.take("str", '"ooTextFile"')
    if file_type.value not in ("ooTextFile", "ooTextFile short"):
        raise InputError(f"not a Praat text file: expected \"ooTextFile\", found "
                         f"{file_type.value!r}", file=source, line=file_type.line)
    obj = s.take("str", '"TextGrid"')
    if obj.value != "TextGrid":
        raise InputError(f"this Praat file holds a {obj.value}, not a TextGrid", file=source,
                         line=obj.line)
    s.number("the TextGrid's xmin")
    s.number("the TextGrid's xmax")
    flag = s.take("flag", "<exists> or <absent>")
    if flag.value == "<absent>":
        return []
    ntiers = s.count("the number of tiers")
    tiers = []
    for _ in range(ntiers):
        cls = s.take("str", 'a tier class ("IntervalTier" or "TextTier")')
        if cls.value not in ("IntervalTier", "TextTier"):
            raise InputError(f"unknown tier class {cls.value!r}", file=source, line=cls.line)
        name = s.take("str", "a tier name").value
        xmin, _ = s.number("the tier's xmin")
        xmax, _ = s.number("the tier's xmax")
        n = s.count("the number of intervals or points")
        entries = []
        for _ in range(n):
            start, line = s.number("a time")
            end = None
            if cls.value == "IntervalTier":
                end, _ = s.number("an interval's end time")
            label = s.take("str", "a label").value
            entries.append(Entry(start, end, label, line))
        tiers.append(Tier(cls.value, name, xmin, xmax, tuple(entries), cls.line))
    return tiers
