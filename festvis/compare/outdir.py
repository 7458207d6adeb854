"""Writing a report directory all at once.

A report is many files (plots, tables, video, page). They are written into a
temporary directory beside the target and the directory is renamed into place
when everything succeeded, so a failed or interrupted run leaves no half
report, and an earlier report in the same place is replaced only by a
complete one. A non-empty directory that is not a festvis report is never
overwritten.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from ..errors import UsageError
from ..fileio import (
    check_not_input,
    commit,
    forget_temporary,
    new_temporary_name,
    remove_temporary,
    temporary_beside,
)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_directory(target: str | os.PathLike[str], marker: str) -> Iterator[Path]:
    """Yield a temporary directory; move it onto ``target`` on success.

    Parameters
    ----------
    target
        The directory to create or replace.
    marker
        A file name that every report of this kind contains: an existing non-empty
        ``target`` without it is not replaced.

    Raises
    ------
    UsageError
        If ``target`` is a file, or a non-empty directory without ``marker``.
    """
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise UsageError("exists and is not a directory", file=target)
    if target.is_dir() and any(target.iterdir()) and not (target / marker).is_file():
        raise UsageError(f"directory is not empty and holds no {marker}: not replacing it; "
                         "name a new or empty directory", file=target)
    check_not_input(target)
    tmp = temporary_beside(target, directory=True)
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        if target.exists():
            old = new_temporary_name(target.parent, target.name + ".old")
            os.replace(target, old)
            os.replace(tmp, target)
            forget_temporary(tmp)
            remove_temporary(old)
        else:
            commit(tmp, target)
    except BaseException:
        remove_temporary(tmp)
        raise
