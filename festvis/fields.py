"""Numbers in input files: the one parser for a numeric field of a text or JSON file.

Every reader that takes a number from a file (MBROLA ``.pho`` durations, corpus CSV
coordinates, reference measurement columns, landmark JSON) calls :func:`parse_number`,
so that a bad field gets the same :class:`~festvis.errors.InputError` everywhere: the
file, the line, what the field is, and what was found.

Examples
--------
>>> parse_number("12.5", "a duration in ms", file="x.pho", line=3)
12.5
>>> try:
...     parse_number("abc", "column 'y'", file="points.csv", line=7)
... except InputError as exc:
...     print(exc)
points.csv:7: column 'y' 'abc' is not a number
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from .errors import InputError


def parse_number(value: Any, what: str, *, file: str | os.PathLike[str] | None = None,
                 line: int | None = None, text: bool = True) -> float:
    """Return a file field as a finite float, or raise :class:`InputError`.

    Parameters
    ----------
    value
        The field: text (``text=True``, as read from a text file) or a number (as a JSON
        parser gives it).
    what
        The field's name in the message (``"a duration in ms"``, ``"column 'jaw1':"``).
    file, line
        Where the field is.
    text
        ``True``: text is parsed with :func:`float`; ``False`` (JSON): only a JSON
        number is a number, and the text ``"3"`` is refused.

    Raises
    ------
    InputError
        ``WHAT VALUE is not a number`` or ``... is not a finite number``.
    """
    number: float | None = None
    if isinstance(value, str) and text:
        try:
            number = float(value)
        except ValueError:
            number = None
        shown = repr(value.strip())
    else:
        if isinstance(value, int | float) and not isinstance(value, bool):
            number = float(value)
        shown = repr(value) if text else json.dumps(value)
    if number is None:
        raise InputError(f"{what} {shown} is not a number", file=file, line=line)
    if not math.isfinite(number):
        raise InputError(f"{what} {shown} is not a finite number", file=file, line=line)
    return number
