"""Small I/O helpers shared by every writer: atomic outputs, reading inputs.

Outputs are written to a temporary file in the target's directory and renamed
into place, so an interrupted or failing run never leaves a half-written file.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import InputError, OutputError


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``target``; rename it onto ``target`` on success.

    The temporary file keeps ``target``'s suffix so that tools choosing a format by
    extension (ffmpeg, imageio, matplotlib) behave as for the real name. A missing
    folder of ``target`` is made. On an exception the temporary file, and any folder
    made for it, are removed and ``target`` is left untouched.

    Raises
    ------
    OutputError
        If ``target``'s folder cannot be made or written to, or ``target`` is a
        directory.
    """
    target = Path(target)
    made = [p for p in (target.parent, *target.parent.parents) if not p.exists()]
    tmp_path = _temporary_beside(target)
    try:
        yield tmp_path
    except BaseException:
        _remove(tmp_path, made)
        raise
    try:
        os.replace(tmp_path, target)
    except OSError as exc:
        _remove(tmp_path, made)
        what = "is a directory" if target.is_dir() else exc.strerror
        raise OutputError(f"cannot write: {what}", file=target) from None


def _remove(tmp_path: Path, made: list[Path]) -> None:
    """Remove a temporary file and the folders made for it (deepest first, if empty)."""
    tmp_path.unlink(missing_ok=True)
    for folder in made:
        try:
            folder.rmdir()
        except OSError:
            break


def _temporary_beside(target: Path) -> Path:
    """Make ``target``'s folder if needed and an empty temporary file in it.

    Raises
    ------
    OutputError
        If the folder cannot be made (a file is in the way, no permission) or
        written to.
    """
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        blocking = next((p for p in (target.parent, *target.parent.parents)
                         if p.exists() and not p.is_dir()), None)
        why = f"{blocking} is not a directory" if blocking else exc.strerror
        raise OutputError(f"cannot write: {why}", file=target) from None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".part{target.suffix}",
                                   dir=target.parent)
    except OSError as exc:
        raise OutputError(f"cannot write in {target.parent}: {exc.strerror}",
                          file=target) from None
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates the file private (0600); give the output the permissions a plain
    # open() would have given it, i.e. 0666 less the process's umask.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    return tmp_path


def write_text_atomic(target: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding=encoding)


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def read_input_bytes(path: str | os.PathLike[str]) -> bytes:
    """Read a whole input file, or standard input for ``"-"``.

    Raises
    ------
    InputError
        If the file does not exist, is a directory or cannot be read.
    """
    if str(path) == "-":
        return sys.stdin.buffer.read()
    p = Path(path)
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise InputError("no such file", file=p) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", file=p) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", file=p) from None


def read_input_text(path: str | os.PathLike[str], expected: str = "a text file") -> str:
    """Read a whole UTF-8 text input (a byte-order mark is dropped), or standard input.

    Parameters
    ----------
    path
        The file, or ``"-"`` for standard input.
    expected
        What the file should be, for the message when it is not text (``"a TOML
        parameter file"``).

    Raises
    ------
    InputError
        As :func:`read_input_bytes`, or if the file is not UTF-8 text.
    """
    data = read_input_bytes(path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start}); expected "
                         f"{expected}", file=path) from None


def parse_toml(text: str, file: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Parse TOML text; a syntax error is an :class:`InputError` naming ``file`` and line."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column \d+\)", str(exc))
        msg = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)", "", str(exc))
        raise InputError(f"invalid TOML: {msg}", file=file,
                         line=int(m.group(1)) if m else None) from None


def read_toml(path: str | os.PathLike[str], expected: str = "a TOML file") -> dict[str, Any]:
    """Read and parse a TOML input file (:func:`read_input_text` then :func:`parse_toml`)."""
    return parse_toml(read_input_text(path, expected), path)
