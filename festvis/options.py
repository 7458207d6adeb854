"""Options: one table of limits, and the option groups as frozen dataclasses.

:data:`LIMITS` is the one table of what a numeric option may be. Two rules matter most
and have one owner each: the frame rate (:func:`festvis.frames.check_fps`) and the frame
size (:func:`parse_size`, plus :func:`video_size_problem` for H.264). Every caller (the
command line, a batch manifest, compare, the library) checks through them, and names the
option in its own vocabulary: ``--fps`` on the command line, ``column 'fps'`` in a
manifest, ``fps`` in the library.

:class:`ReadOptions`
    how an input segmentation is read (format, TextGrid tier, phone set, unknown phones).

The command line builds them with ``from_args(args)``; the library takes them as
keyword arguments.

Examples
--------
>>> parse_size("640x480", "--size")
(640, 480)
>>> try:
...     parse_size("8x8", "column 'size'")
... except UsageError as exc:
...     print(exc)
column 'size': frame size must be WIDTHxHEIGHT in pixels, each from 16 to 8192, not '8x8'
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .errors import UsageError
from .frames import MAX_FPS


@dataclass(frozen=True)
class Limit:
    """The range of a numeric option: ``low <= value <= high`` (``low`` excluded if open)."""

    low: float
    high: float
    unit: str
    integer: bool = False
    open_low: bool = False

    def describe(self) -> str:
        """``"more than 0 and at most 1000 frames/s"`` or ``"from 16 to 8192 pixels"``."""
        if self.open_low:
            return f"more than {self.low:g} and at most {self.high:g} {self.unit}".rstrip()
        return f"from {self.low:g} to {self.high:g} {self.unit}".rstrip()


#: The one table of limits. Frame rates (``fps``, ``analysis_fps``) are checked by
#: :func:`festvis.frames.check_fps` against the same numbers.
LIMITS: dict[str, Limit] = {
    "fps": Limit(0.0, MAX_FPS, "frames/s", open_low=True),
    "analysis_fps": Limit(0.0, MAX_FPS, "frames/s", open_low=True),
    "size": Limit(16, 8192, "pixels", integer=True),  # each of width and height
    "crf": Limit(0, 51, "", integer=True),
    "threads": Limit(1, 64, "", integer=True),
    "samples": Limit(1, 16, "", integer=True),
}

_SIZE_TEXT = re.compile(r"\s*(\d+)\s*[xX×*]\s*(\d+)\s*")


def size_problem(value: Any) -> tuple[tuple[int, int] | None, str | None]:
    """Parse a frame size (``"640x480"`` or ``(640, 480)``): ``(size, None)`` or ``(None, why)``."""
    lim = LIMITS["size"]
    size = None
    if isinstance(value, str):
        m = _SIZE_TEXT.fullmatch(value)
        size = (int(m.group(1)), int(m.group(2))) if m else None
    elif isinstance(value, Sequence) and len(value) == 2 and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value):
        size = (int(value[0]), int(value[1]))
    if size is not None and all(lim.low <= n <= lim.high for n in size):
        return size, None
    if isinstance(value, Sequence) and not isinstance(value, str):
        shown = "x".join(str(v) for v in value)
    else:
        shown = repr(value)
    return None, (f"frame size must be WIDTHxHEIGHT in pixels, each from {lim.low:g} to "
                  f"{lim.high:g}, not {shown}")


def parse_size(value: Any, option: str = "size") -> tuple[int, int]:
    """The one frame-size rule: ``(width, height)`` in pixels, each from 16 to 8192.

    Raises
    ------
    UsageError
        Naming ``option`` as the caller knows it (``--size``, ``column 'size'``).
    """
    size, problem = size_problem(value)
    if size is None:
        raise UsageError(f"{option}: {problem}")
    return size


def video_size_problem(size: tuple[int, int]) -> str | None:
    """Why H.264 video (yuv420p) cannot have this frame size (odd sides), or None."""
    if size[0] % 2 or size[1] % 2:
        return (f"H.264 video (yuv420p) needs an even width and height, got "
                f"{size[0]}x{size[1]}")
    return None

#: What an unknown phone does: stop (``"error"``) or map it by its features (``"warn"``).
UNKNOWN_POLICIES = ("error", "warn")


@dataclass(frozen=True)
class ReadOptions:
    """How an input segmentation is read and mapped onto German SAMPA.

    Attributes
    ----------
    format
        A reader name (``"pho"``, ``"textgrid"`` ...); ``None`` sniffs it from the content.
    tier
        TextGrids: the phone tier's name (default: chosen by name).
    phoneset
        The labels' phone set (a file in ``lexicon/``); ``None`` detects it.
    unknown
        ``"error"`` (an unknown phone stops with an error) or ``"warn"`` (map it by its
        features and list it in the notes).
    """

    format: str | None = None
    tier: str | None = None
    phoneset: str | None = None
    unknown: str = "error"

    def __post_init__(self) -> None:
        if self.unknown not in UNKNOWN_POLICIES:
            raise UsageError(f"unknown={self.unknown!r}: expected one of "
                             f"{', '.join(UNKNOWN_POLICIES)}")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ReadOptions:
        """The options a command's ``--format``, ``--tier``, ``--phoneset``, ``--unknown`` give."""
        return cls(format=getattr(args, "format", None), tier=getattr(args, "tier", None),
                   phoneset=getattr(args, "phoneset", None),
                   unknown=getattr(args, "unknown", "error"))
