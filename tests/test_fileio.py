"""Atomic outputs: all or nothing, with ordinary permissions."""

from __future__ import annotations

import os
import stat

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


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in read-only folders")
def test_output_in_a_read_only_folder_is_an_output_error(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="cannot write"):
            write_text_atomic(folder / "out.csv", "x")
    finally:
        folder.chmod(0o755)
