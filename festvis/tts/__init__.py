"""Speech synthesizers festvis drives: Festival, MBROLA, and the built-in espeak-ng front end."""

from __future__ import annotations

import os
import shutil

from ..errors import ToolError


def find_program(program: str | os.PathLike[str] | None, default: str, label: str,
                 install_hint: str) -> str:
    """Return the path of an external program, ``default`` on ``PATH`` unless ``program``.

    Raises
    ------
    ToolError
        If it cannot be found: ``"<label> ('<name>') is not installed or not found on
        PATH; <install_hint>"``.
    """
    name = default if program is None else os.fspath(program)
    found = shutil.which(name)
    if found is None:
        where = "on PATH" if os.sep not in name else "there"
        raise ToolError(f"{label} ('{name}') is not installed or not found {where}; "
                        + install_hint)
    return found
