"""Where a batch writes: item ids as safe relative paths inside the output directory.

Every item ``ID`` writes ``OUTDIR/ID.mp4``, ``OUTDIR/ID.wav`` (conditions with
sound) and ``OUTDIR/ID.item.json`` (its record: the configuration hash and the
SHA-256 of its files, written last, so its presence means the item is complete).
An id may contain ``/`` to make sub-folders, but nothing that could write outside
``OUTDIR``: no absolute paths, no ``..``, no hidden names, no backslashes, drive
letters or control characters.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path

from ..errors import UsageError
from ..fileio import write_bytes_atomic

#: One path component of an id: starts with a letter or digit; letters, digits, ``. _ -``.
_COMPONENT = re.compile(r"^[^\W_][\w.\-]*$")
MAX_ID_LENGTH = 200

RESULTS_CSV = "results.csv"
RESULTS_JSON = "results.json"
LISTS_DIR = "lists"
LOCK_FILE = ".festvis-batch.lock"

#: Temporary files left by :func:`festvis.fileio.atomic_path` when a run is killed.
_TEMPORARY = re.compile(r"^\..+\.part(\.[A-Za-z0-9]+)?$")
#: Temporary directories of the video writer (``mkdtemp(prefix=".NAME.mp4.")``).
_TEMPORARY_DIR = re.compile(r"^\..+\.(mp4|m4v|mov|mkv|gif|wav)\.[A-Za-z0-9_]{8}$")


def check_id(item_id: str, outdir: Path) -> str | None:
    """Return why ``item_id`` cannot name outputs inside ``outdir``, or ``None`` if it can.

    Parameters
    ----------
    item_id
        The id as written in the manifest.
    outdir
        The batch's output directory (it need not exist yet).
    """
    if not item_id:
        return "the id is empty"
    if len(item_id) > MAX_ID_LENGTH:
        return f"the id is longer than {MAX_ID_LENGTH} characters"
    if item_id.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", item_id):
        return f"id {item_id!r} is an absolute path; it would write outside the output directory"
    if "\\" in item_id:
        return f"id {item_id!r} contains a backslash; use '/' for sub-folders"
    parts = item_id.split("/")
    if any(p in ("..", ".") for p in parts):
        return f"id {item_id!r} contains '..' or '.'; it would write outside the output directory"
    for part in parts:
        if not _COMPONENT.match(part):
            return (f"id {item_id!r}: each part must start with a letter or digit and contain "
                    "only letters, digits, '.', '_' and '-'")
    root = outdir.resolve()
    target = (root / item_id).resolve()
    if root != target and root not in target.parents:
        return f"id {item_id!r} would write outside the output directory (through a link)"
    return None


def video_path(outdir: Path, item_id: str) -> Path:
    """The item's video, ``OUTDIR/ID.mp4``."""
    return outdir / f"{item_id}.mp4"


def wav_path(outdir: Path, item_id: str) -> Path:
    """The item's soundtrack as WAV, ``OUTDIR/ID.wav``."""
    return outdir / f"{item_id}.wav"


def record_path(outdir: Path, item_id: str) -> Path:
    """The item's record (configuration hash, file hashes), ``OUTDIR/ID.item.json``."""
    return outdir / f"{item_id}.item.json"


def relative_name(outdir: Path, path: Path) -> str:
    """``path`` relative to ``outdir`` with ``/`` separators (as stored in records)."""
    return Path(os.path.relpath(path, outdir)).as_posix()


def write_text_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` atomically unless it already holds exactly that text.

    Returns whether the file was written (a rerun that changes nothing writes nothing).
    """
    data = text.encode("utf-8")
    try:
        if path.read_bytes() == data:
            return False
    except OSError:
        pass
    write_bytes_atomic(path, data)
    return True


def remove_temporaries(outdir: Path) -> list[Path]:
    """Delete half-written temporaries that a killed run left in ``outdir``; return them.

    These are the files of :func:`festvis.fileio.atomic_path` (``.NAME.XXXX.part.EXT``)
    and the working directories of the video writer (``.NAME.mp4.XXXXXXXX``).
    """
    removed: list[Path] = []
    if not outdir.is_dir():
        return removed
    for path in sorted(outdir.rglob(".*")):
        if path.is_file() and _TEMPORARY.match(path.name):
            path.unlink(missing_ok=True)
            removed.append(path)
        elif path.is_dir() and _TEMPORARY_DIR.match(path.name):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


@contextlib.contextmanager
def batch_lock(outdir: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``outdir`` for the duration of a batch.

    Two batches writing into one directory at once would race on the same files;
    the second is refused. The lock goes with the process, so a killed batch does not
    leave the directory locked.

    Raises
    ------
    UsageError
        If another batch holds the lock.
    """
    outdir.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(outdir / LOCK_FILE, "a+b") as handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError("another festvis batch is writing into this directory",
                             file=outdir) from None
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
