"""Batch workers die with their batch (issue 18, item 3).

``kill -9`` of only the main ``festvis batch`` process used to leave its workers (and
multiprocessing's resource tracker) running, writing into OUTDIR past the lock.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from festvis.cli import main

ROWS = ["Mama", "Oma", "Papa", "Ba", "Ga", "Mama Oma", "Oma Papa", "Papa Mama"]


def _manifest(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "m.csv"
    lines = ["id,input,size,fps"] + [f"i{k},{text},96x72,10" for k, text in enumerate(ROWS)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _tree(outdir: Path) -> dict[str, str]:
    return {p.relative_to(outdir).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(outdir.rglob("*")) if p.is_file()}


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    out = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as fh:
                fields = fh.read().rsplit(b")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != b"Z":
            out.add(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except OSError:
        return False


def test_workers_die_with_a_killed_batch_and_the_rerun_is_identical(tmp_path):
    manifest = _manifest(tmp_path / "in")
    reference = tmp_path / "reference"
    assert main(["-q", "batch", str(manifest), "-o", str(reference), "--jobs", "2"]) == 0
    outdir = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "festvis", "-q", "batch", str(manifest),
                             "-o", str(outdir), "--jobs", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    workers: set[int] = set()
    while time.monotonic() < deadline and proc.poll() is None:
        workers = _children(proc.pid)
        done = sum(n.endswith(".item.json") for _, _, ns in os.walk(outdir) for n in ns)
        if len(workers) >= 2 and done >= 1:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the batch ended before it could be killed"
    assert len(workers) >= 2  # the pool's workers (and the resource tracker)
    proc.send_signal(signal.SIGKILL)  # the main process only, not its group
    proc.wait()
    killed_at = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - killed_at < 10:
        time.sleep(0.05)
    survivors = [w for w in workers if _alive(w)]
    assert not survivors, f"workers {survivors} outlived the batch by 10 s"
    gone_after = time.monotonic() - killed_at
    assert gone_after < 5, f"the workers took {gone_after:.1f} s to stop"
    assert main(["-q", "batch", str(manifest), "-o", str(outdir), "--jobs", "2"]) == 0
    assert _tree(outdir) == _tree(reference)
    assert not [p for p in outdir.rglob("*") if "festvis-tmp" in p.name]


def test_a_new_batch_waits_for_workers_still_holding_the_outdir(tmp_path):
    """The lock covers every writing process: a worker of an old batch holds it."""
    from festvis.batch.layout import batch_lock, hold_worker_lock
    from festvis.errors import UsageError

    outdir = tmp_path / "out"
    outdir.mkdir()
    read, write = os.pipe()
    ready_r, ready_w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - an orphaned worker of a killed batch
        os.close(write)
        hold_worker_lock(outdir)
        os.write(ready_w, b"1")
        os.read(read, 1)
        os._exit(0)
    os.close(read)
    assert os.read(ready_r, 1) == b"1"
    import festvis.batch.layout as layout

    real = layout._wait_for_old_workers
    try:
        layout._wait_for_old_workers = lambda o, f: real(o, f, timeout_s=0.5)
        lock = batch_lock(outdir)
        try:
            lock.__enter__()
        except UsageError as exc:
            assert "still" in str(exc)
        else:  # pragma: no cover - the failure being tested for
            lock.__exit__(None, None, None)
            raise AssertionError("a new batch started while a worker held the directory")
    finally:
        layout._wait_for_old_workers = real
        os.write(write, b"1")
        os.waitpid(pid, 0)
    with batch_lock(outdir):  # the worker is gone: the directory is free
        pass


def test_a_batch_item_does_not_write_over_its_own_input(tmp_path, capsys):
    """A row whose audio lies in OUTDIR under the name of the item's own WAV output."""
    import numpy as np
    from scipy.io import wavfile

    outdir = tmp_path / "out"
    outdir.mkdir()
    rate = 16000
    t = np.arange(int(0.6 * rate)) / rate
    wavfile.write(outdir / "x.wav", rate, np.round(8000 * np.sin(2 * np.pi * 140 * t))
                  .astype(np.int16))
    before = (outdir / "x.wav").read_bytes()
    (tmp_path / "mama.pho").write_text("_ 60\nm 80\na: 150\nm 80\na 130\n_ 60\n")
    manifest = tmp_path / "m.csv"
    manifest.write_text("id,input,audio,size,fps,condition,noise,snr_db\n"
                        "x,mama.pho,out/x.wav,96x72,10,av,white,0\n")
    assert main(["-q", "batch", str(manifest), "-o", str(outdir), "--jobs", "1"]) == 1
    err = capsys.readouterr().err
    assert "input of this command" in err and "x.wav" in err
    assert (outdir / "x.wav").read_bytes() == before
