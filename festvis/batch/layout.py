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
from collections.abc import Iterator
from pathlib import Path

from ..errors import OutputError, UsageError
from ..fileio import remove_stale_temporaries, write_bytes_atomic

#: One path component of an id: starts with a letter or digit; letters, digits, ``. _ -``.
_COMPONENT = re.compile(r"^[^\W_][\w.\-]*$")
MAX_ID_LENGTH = 200

RESULTS_CSV = "results.csv"
RESULTS_JSON = "results.json"
LISTS_DIR = "lists"
LOCK_FILE = ".festvis-batch.lock"
#: Held (shared) by every worker process of a batch while it lives.
WORKER_LOCK_FILE = ".festvis-batch.workers.lock"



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
    """Delete the temporaries that a killed festvis run left in ``outdir``; return them.

    Only what a dead festvis process recorded in its journal is touched (see
    :func:`festvis.fileio.remove_stale_temporaries`): a user's ``.draft.part`` or a
    running batch's working folders stay.
    """
    return remove_stale_temporaries(outdir)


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
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        handle = open(outdir / LOCK_FILE, "a+b")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise OutputError(f"cannot write into the output directory: {exc.strerror}",
                          file=outdir) from None
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        with handle:
            yield
        return
    with handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError("another festvis batch is writing into this directory",
                             file=outdir) from None
        try:
            _wait_for_old_workers(outdir, fcntl)
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def _wait_for_old_workers(outdir: Path, fcntl, timeout_s: float = 10.0) -> None:
    """Wait until no worker of an earlier batch holds ``outdir``'s worker lock.

    Workers die with their batch (see :func:`festvis.batch.executors.die_with_parent`);
    this covers the second or so they take to notice.

    Raises
    ------
    UsageError
        If workers of an earlier batch still hold it after ``timeout_s`` seconds.
    """
    import time

    deadline = time.monotonic() + timeout_s
    with open(outdir / WORKER_LOCK_FILE, "a+b") as handle:
        while True:
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise UsageError("worker processes of an earlier festvis batch are still "
                                     "writing into this directory", file=outdir) from None
                time.sleep(0.1)
                continue
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
            return


_worker_lock = None


def hold_worker_lock(outdir: Path) -> None:
    """Hold ``outdir``'s worker lock (shared) for the rest of this worker process's life."""
    global _worker_lock
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return
    handle = open(outdir / WORKER_LOCK_FILE, "a+b")  # noqa: SIM115 - held until exit
    fcntl.flock(handle.fileno(), fcntl.LOCK_SH)
    _worker_lock = handle
