"""Errors that festvis reports to its users.

Every mistake in a user's input (a malformed file, an unknown phone, a missing
tool) raises a :class:`FestvisError` subclass. The CLI prints ``str(error)`` as
one line and exits with status 2; a traceback means a bug in festvis.
"""

from __future__ import annotations

from os import PathLike


class FestvisError(Exception):
    """Base class of all errors caused by input, options or the environment.

    Parameters
    ----------
    message
        What is wrong and, where useful, what was expected.
    file
        The file the problem is in, if any (``"-"`` or ``"<stdin>"`` for standard input).
    line
        The 1-based line number in ``file``, if there is one.
    """

    def __init__(
        self, message: str, *, file: str | PathLike[str] | None = None, line: int | None = None
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = None if file is None else str(file)
        self.line = line

    def __str__(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file if self.line is None else f"{self.file}:{self.line}"
            where += ": "
        elif self.line is not None:
            where = f"line {self.line}: "
        return f"{where}{self.message}".replace("\n", " ")


class InputError(FestvisError):
    """An input file is malformed, inconsistent or of an unsupported format."""


class UnknownPhoneError(InputError):
    """A phone symbol is not in the phone set (and ``--unknown warn`` was not given)."""


class ModelError(FestvisError):
    """A model or corpus file is invalid, of the wrong version, or inconsistent."""


class UsageError(FestvisError):
    """Options that contradict each other or name something that does not exist."""


class OutputError(FestvisError):
    """An output cannot be written: its folder cannot be made or is not writable."""


class ToolError(FestvisError):
    """An external tool (Festival, MBROLA, ffmpeg, espeak-ng, Chromium) is missing or failed."""
