"""Atomic outputs: all or nothing, with ordinary permissions."""

from __future__ import annotations

import os
import stat

import pytest

from festvis.errors import InputError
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
