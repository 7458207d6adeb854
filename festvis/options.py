"""Options as frozen dataclasses, validated once where they are built.

Each group of settings is one dataclass:

:class:`ReadOptions`
    how an input segmentation is read (format, TextGrid tier, phone set, unknown phones).

The command line builds them with ``from_args(args)``; the library takes them as
keyword arguments.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from .errors import UsageError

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
