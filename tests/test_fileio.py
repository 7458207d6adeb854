"""Atomic outputs: all or nothing, with ordinary permissions."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from festvis.errors import InputError, OutputError
from festvis.fileio import atomic_path, read_input_bytes, write_text_atomic


def test_atomic_write_replaces_only_on_success(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_atomic_write_keeps_suffix_and_umask_permissions(tmp_path):
    target = tmp_path / "sub" / "x.json"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".json" and tmp.parent == target.parent
        tmp.write_text("{}")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_read_input_bytes_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_input_bytes(tmp_path / "missing.pho")
    with pytest.raises(InputError, match="directory"):
        read_input_bytes(tmp_path)
    write_text_atomic(tmp_path / "a.txt", "hi")
    assert read_input_bytes(tmp_path / "a.txt") == b"hi"


def test_output_under_a_file_is_an_output_error(tmp_path):
    blocker = tmp_path / "utt.pho"
    blocker.write_text("a 80\n")
    with pytest.raises(OutputError, match=r"utt\.pho is not a directory"), \
            atomic_path(blocker / "sub" / "out.csv"):
        pass  # pragma: no cover - not reached
    assert blocker.read_text() == "a 80\n"


def test_output_onto_a_directory_is_an_output_error(tmp_path):
    (tmp_path / "out.csv").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        write_text_atomic(tmp_path / "out.csv", "x")
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_folders_made_for_a_failed_output_are_removed(tmp_path):
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "a" / "b" / "out.csv") as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def _write_as(user: int | None, target: Path) -> str:
    """Try the atomic write in a forked child, as ``user`` if given; return its message."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        code = 1
        try:
            os.close(read)
            if user is not None:
                os.setgid(user)
                os.setuid(user)
            try:
                write_text_atomic(target, "x")
                code = 0
            except OutputError as exc:
                os.write(write, str(exc).encode())
                code = 3
        finally:
            os._exit(code)
    os.close(write)
    with os.fdopen(read) as pipe:
        message = pipe.read()
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 3, message
    return message


def test_output_in_a_read_only_folder_is_an_output_error(tmp_path):
    """A folder the user may not write to gives a one-line OutputError and no file.

    Root may write anywhere, so under root (as in CI) the write runs as user 'nobody'
    (in a forked child) in a folder that only root may write to.
    """
    import shutil
    import tempfile

    if os.geteuid() == 0:
        base = Path(tempfile.mkdtemp(prefix="festvis-ro-"))
        base.chmod(0o755)
        user: int | None = 65534  # nobody
    else:
        base, user = tmp_path, None
    folder = base / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        message = _write_as(user, folder / "out.csv")
        assert "cannot write" in message and str(folder / "out.csv") in message
        assert "\n" not in message
        assert list(folder.iterdir()) == []
    finally:
        folder.chmod(0o755)
        if user is not None:
            shutil.rmtree(base)
