"""Never lose a user's file (issue 18): outputs over inputs, companions, temporaries, signals.

Each test reproduces one finding of the adversarial pass and checks that it now holds.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _forked import become_nobody, one_error_line, run_forked

from festvis import fileio
from festvis.batch.layout import remove_temporaries
from festvis.cli import main
from festvis.errors import ModelError, OutputError
from festvis.fileio import atomic_path, temporary_beside

DATA = Path(__file__).parent / "data"
PHO = DATA / "mama.pho"


# -- 1. no output over an input of the same command ------------------------------------------

@pytest.fixture
def textgrid(tmp_path) -> Path:
    """A TextGrid made by festvis from the .pho (tiers phones, visemes, keyframes)."""
    tg = tmp_path / "x.TextGrid"
    assert main(["-q", "curves", str(PHO), "-o", str(tmp_path / "seed.csv"),
                 "--textgrid", str(tg)]) == 0
    return tg


def test_curves_textgrid_over_its_own_input_is_refused(textgrid, tmp_path, capsys):
    before = textgrid.read_bytes()
    capsys.readouterr()
    assert main(["curves", str(textgrid), "-o", str(tmp_path / "c.csv"),
                 "--textgrid", str(textgrid)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "input" in line and str(textgrid) in line
    assert textgrid.read_bytes() == before
    assert not (tmp_path / "c.csv").exists()  # nothing half written either
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seed.csv", "x.TextGrid"]


@pytest.mark.parametrize("link", ["symlink", "hardlink", "dotdot"])
def test_an_input_reached_through_a_link_is_refused(textgrid, tmp_path, capsys, link):
    before = textgrid.read_bytes()
    other = tmp_path / "sub"
    other.mkdir()
    if link == "symlink":
        alias = other / "alias.TextGrid"
        alias.symlink_to(textgrid)
    elif link == "hardlink":
        alias = other / "alias.TextGrid"
        os.link(textgrid, alias)
    else:
        alias = other / ".." / textgrid.name
    assert main(["curves", str(textgrid), "-o", str(tmp_path / "c.csv"),
                 "--textgrid", str(alias)]) == 2
    assert "input" in one_error_line(capsys.readouterr().err)
    assert textgrid.read_bytes() == before


def test_curves_over_a_pho_input_is_refused(tmp_path, capsys):
    pho = tmp_path / "in.pho"
    pho.write_bytes(PHO.read_bytes())
    alias = tmp_path / "in.json"  # the suffix check passes; the file is the input
    alias.symlink_to(pho)
    assert main(["curves", str(pho), "-o", str(alias)]) == 2
    assert "input" in one_error_line(capsys.readouterr().err)
    assert pho.read_bytes() == PHO.read_bytes()


def test_the_check_is_scoped_to_a_command(tmp_path):
    """A library user may rewrite a file read earlier; inside a command it is refused."""
    f = tmp_path / "a.txt"
    f.write_text("input")
    fileio.read_input_bytes(f)
    fileio.write_text_atomic(f, "rewritten")  # no command: allowed
    with fileio.command_scope():
        fileio.read_input_bytes(f)
        with pytest.raises(OutputError, match="input of this command"):
            fileio.write_text_atomic(f, "lost")
    assert f.read_text() == "rewritten"


def test_an_input_read_after_the_output_was_opened_is_still_protected(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("input")
    with fileio.command_scope(), pytest.raises(OutputError), atomic_path(f) as tmp:
        fileio.read_input_bytes(f)  # read while the output is being made
        tmp.write_text("lost")
    assert f.read_text() == "input"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


# -- 4. temporaries: festvis's own names, recorded; cleanup touches only those --------------

def _in_child(body, *, kill: bool = True) -> None:
    """Run ``body()`` in a forked child that then dies by SIGKILL (a killed run)."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            body()
        finally:
            if kill:
                os.kill(os.getpid(), signal.SIGKILL)
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    if kill:
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL


def test_cleanup_removes_only_what_a_dead_festvis_run_recorded(tmp_path):
    out = tmp_path / "out"
    photos = out / "photos"
    photos.mkdir(parents=True)
    # the user's files that look like temporaries of other tools (or of old festvis)
    users = [out / ".draft.part", photos / ".report.part.txt", out / ".a.k2j3.part.wav"]
    for p in users:
        p.write_text("mine")
    thumbs = photos / ".thumbs.mp4.abcd1234"
    thumbs.mkdir()
    (thumbs / "keep.jpg").write_text("mine")
    open_outputs: list = []

    def killed_writer() -> None:
        for target in (out / "a.wav", photos / "b.item.json"):
            open_outputs.append(atomic_path(target))  # kept open: the run is killed in it
            open_outputs[-1].__enter__().write_text("half")
        d = temporary_beside(out / "c.mp4", directory=True)
        (d / "video.mp4").write_text("half")

    _in_child(killed_writer)
    left = [p for p in out.rglob("*") if p.name.startswith(".festvis-tmp-")]
    assert len(left) == 3  # two files and the video writer's folder
    removed = remove_temporaries(out)
    assert sorted(removed) == sorted(left)
    assert not any(p.exists() for p in left)
    assert all(p.read_text() == "mine" for p in users)
    assert (thumbs / "keep.jpg").read_text() == "mine"


def test_a_running_processes_temporaries_are_not_touched(tmp_path):
    """``--force`` into a parent of a running batch's OUTDIR must not delete its files."""
    read, write = os.pipe()
    ready_r, ready_w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child: a festvis run still writing
        os.close(write)
        d = temporary_beside(tmp_path / "run" / "x.mp4", directory=True)
        (d / "video.mp4").write_text("being written")
        os.write(ready_w, b"1")
        os.read(read, 1)  # wait until the parent is done
        os._exit(0 if (d / "video.mp4").exists() else 5)
    os.close(read)
    assert os.read(ready_r, 1) == b"1"
    assert remove_temporaries(tmp_path) == []
    os.write(write, b"1")
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0  # its working folder survived


def test_the_next_run_removes_stale_temporaries_of_a_killed_one(tmp_path, capsys):
    def killed() -> None:
        with fileio.private_temporary_directory("mbrola") as tmp:
            Path(tmp, "speech.wav").write_bytes(b"RIFF")
            d = temporary_beside(tmp_path / "a.mp4", directory=True)
            (d / "audio.wav").write_bytes(b"x" * 1000)
            os.kill(os.getpid(), signal.SIGKILL)

    _in_child(killed)
    stale = [p for p in Path(os.environ.get("TMPDIR", "/tmp")).glob("festvis-tmp-*-mbrola")]
    stale += list(tmp_path.glob(".festvis-tmp-*"))
    assert len(stale) >= 2
    assert main(["-q", "curves", str(PHO), "-o", str(tmp_path / "c.csv")]) == 0
    assert not any(p.exists() for p in stale)


# -- 8. SIGTERM cleans up as SIGINT does -----------------------------------------------------

@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_a_signal_during_render_leaves_nothing(tmp_path, sig):
    """SIGTERM or SIGINT while ``render --mbrola`` works: no folder beside the output, no
    festvis temporary in the temp dir. After SIGKILL (nothing can clean up), the next run
    into the same place removes them."""
    from conftest import require_tool

    require_tool("mbrola", "render --mbrola")
    from festvis.tts.mbrola import find_voice

    try:
        find_voice("de2")
    except Exception:
        if os.environ.get("FESTVIS_REQUIRE_TOOLS"):
            raise
        pytest.skip("no MBROLA de2 voice")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    long_pho = tmp_path / "long.pho"
    long_pho.write_text("_ 100\n" + "m 80\na 120\n" * 150 + "_ 100\n")
    env = {**os.environ, "TMPDIR": str(tmpdir)}
    out = tmp_path / "a.mp4"
    proc = subprocess.Popen([sys.executable, "-m", "festvis", "render", str(long_pho),
                             "--mbrola", "de2", "--size", "320x240", "-o", str(out)],
                            env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list(tmp_path.glob(".festvis-tmp-*")):
        time.sleep(0.02)
    assert list(tmp_path.glob(".festvis-tmp-*")), "render did not start writing"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
        assert list(tmp_path.glob(".festvis-tmp-*"))  # left behind, as by any killed run
        rc = subprocess.run([sys.executable, "-m", "festvis", "-q", "curves", str(long_pho),
                             "-o", str(tmp_path / "c.csv")], env=env).returncode
        assert rc == 0
        (tmp_path / "c.csv").unlink()
    else:
        assert proc.returncode == (143 if sig == signal.SIGTERM else 130), err
        assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.pho", "tmp"]
    assert list(tmpdir.iterdir()) == []


# -- 5. companions follow the main output's rule ---------------------------------------------

def test_model_export_refuses_to_replace_a_neighbours_files(tmp_path, capsys):
    png, mtl = tmp_path / "head.png", tmp_path / "head.mtl"
    png.write_bytes(b"my photo")
    mtl.write_text("my material")
    assert main(["model", "export", "-o", str(tmp_path / "head.obj")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--force" in line
    assert png.read_bytes() == b"my photo" and mtl.read_text() == "my material"
    assert not (tmp_path / "head.obj").exists()
    assert main(["-q", "model", "export", "--force", "-o", str(tmp_path / "head.obj")]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and "head.png" in mtl.read_text()


def test_festival_keep_refuses_to_replace_festival_wav(tmp_path, capsys):
    from conftest import require_tool

    require_tool("festival", "festival --keep")  # without it the missing tool is the error
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "festival.wav").write_bytes(b"my recording")
    rc = main(["festival", "Hallo", "--keep", str(keep), "-o", str(tmp_path / "x.mp4")])
    assert rc == 2
    assert "--force" in one_error_line(capsys.readouterr().err)
    assert (keep / "festival.wav").read_bytes() == b"my recording"


# -- 6. what is written is what loading accepts ----------------------------------------------

def test_a_model_that_would_not_load_is_not_written(tmp_path):
    import dataclasses

    from festvis.model import load_model, save_model

    model = load_model(None)
    bad = dataclasses.replace(model, basis=np.asarray(model.basis) * 1e300 * 1e300)
    with pytest.raises(ModelError, match="non-finite"):
        save_model(bad, tmp_path / "bad.npz")
    assert list(tmp_path.iterdir()) == []


# -- 7. environment errors are one line, exit 2, nothing left -----------------------------

@pytest.mark.parametrize("name", ["a.gif", "frames", "a.mp4"])
def test_render_into_a_read_only_folder_is_an_output_error(name):
    import shutil
    import tempfile

    from festvis.render.video import FrameWriter

    top = Path(tempfile.mkdtemp(prefix="festvis-test-ro-"))  # pytest's tmp_path is 0700
    os.chmod(top, 0o755)
    ro = top / "ro"
    ro.mkdir(mode=0o755)

    def body() -> str:
        try:
            FrameWriter(ro / name, fps=10, size=(16, 16))
        except OutputError as exc:
            return f"OutputError: {exc}"
        return "no error"

    try:
        message = run_forked(body, become_nobody)
        assert message.startswith("OutputError:") and str(ro) in message, message
        assert list(ro.iterdir()) == []
    finally:
        shutil.rmtree(top)


def test_batch_outdir_under_proc_is_one_line(tmp_path, capsys):
    manifest = tmp_path / "m.csv"
    manifest.write_text("id,input\nx,Hallo\n")
    assert main(["batch", str(manifest), "-o", "/proc/festvis-no-such/out"]) == 2
    assert "/proc/festvis-no-such/out" in one_error_line(capsys.readouterr().err)


def _enospc_after(limit: int):
    """An ``open`` for writing whose files raise ENOSPC after ``limit`` bytes (a full disk)."""
    import builtins
    import errno
    import io

    real_open = builtins.open

    class Full(io.FileIO):
        failed = False

        def write(self, b):
            if self.failed:  # a flush while the file is closed after the error: drop it
                return len(b)
            if self.tell() + len(b) > limit:
                self.failed = True
                raise OSError(errno.ENOSPC, "No space left on device")
            return super().write(b)

    def fake(file, mode="r", *args, **kwargs):
        if any(c in mode for c in "wax") and "festvis-tmp" in os.fspath(file):
            raw = Full(file, mode.replace("t", "").replace("b", "") or "w")
            if "b" in mode:
                return io.BufferedWriter(raw)
            return io.TextIOWrapper(io.BufferedWriter(raw), encoding=kwargs.get("encoding"))
        return real_open(file, mode, *args, **kwargs)

    return fake


@pytest.mark.parametrize("ext", [".csv", ".json"])
def test_disk_full_while_writing_curves(tmp_path, capsys, monkeypatch, ext):
    import builtins
    import io

    monkeypatch.setattr(builtins, "open", _enospc_after(100))
    monkeypatch.setattr(io, "open", builtins.open)
    out = tmp_path / f"c{ext}"
    assert main(["curves", str(PHO), "-o", str(out)]) == 2
    monkeypatch.undo()
    line = one_error_line(capsys.readouterr().err)
    assert str(out) in line and "space" in line.lower()
    assert list(tmp_path.iterdir()) == []


def test_export_gltf_refuses_to_replace_its_bin_neighbour(tmp_path, capsys):
    out = tmp_path / "head.gltf"
    (tmp_path / "head.bin").write_bytes(b"someone's data")
    assert main(["export", str(PHO), "-o", str(out)]) == 2
    assert "--force" in one_error_line(capsys.readouterr().err)
    assert (tmp_path / "head.bin").read_bytes() == b"someone's data" and not out.exists()
    assert main(["-q", "export", str(PHO), "--force", "-o", str(out)]) == 0
    assert (tmp_path / "head.bin").read_bytes() != b"someone's data" and out.exists()


@pytest.mark.parametrize("name", ["a.gif", "frames"])
def test_disk_full_while_rendering_gif_or_png_frames(tmp_path, monkeypatch, name):
    import builtins
    import io

    from festvis.render.video import FrameWriter

    fake = _enospc_after(200)
    monkeypatch.setattr(builtins, "open", fake)
    monkeypatch.setattr(io, "open", fake)
    frame = np.random.default_rng(0).integers(0, 255, (32, 32, 3), dtype=np.uint8)
    with pytest.raises(OutputError, match="space") as info, \
            FrameWriter(tmp_path / name, fps=10, size=(32, 32)) as writer:
        for _ in range(3):
            writer.append(frame)
    monkeypatch.undo()
    assert str(tmp_path / name) in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_an_unexpected_disk_full_in_any_command_is_one_line(tmp_path, capsys, monkeypatch):
    """The CLI's last net: an OSError of the machine's state (ENOSPC, EROFS, EACCES) that a
    command did not turn into a FestvisError is still one line and status 2."""
    import errno

    from festvis.commands import segments

    def full(args):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "x"))

    monkeypatch.setattr(segments, "run", full)
    assert main(["segments", str(PHO)]) == 2
    assert "No space left" in one_error_line(capsys.readouterr().err)


def test_individualize_with_a_huge_known_distance_writes_no_unloadable_model(tmp_path, capsys):
    """``known_distance.cm = 1e300`` used to write a model (exit 0) that ``model info``
    rejected ("basis has non-finite values"); what is written is now checked as loading
    checks it."""
    import json

    from festvis.individualize.synthetic import make_synthetic_person, write_synthetic_person
    from festvis.model import load_model

    person = make_synthetic_person(load_model(None), size=(240, 320), noise_px=0.0, seed=0)
    paths = write_synthetic_person(person, tmp_path / "person")
    doc = json.loads(paths["landmarks"].read_text())
    assert "known_distance" in doc
    doc["known_distance"]["cm"] = 1e300
    paths["landmarks"].write_text(json.dumps(doc))
    out = tmp_path / "person.npz"
    rc = main(["individualize", "--front", str(paths["front"]), "--profile",
               str(paths["profile"]), "--landmarks", str(paths["landmarks"]), "-o", str(out)])
    assert rc == 2
    line = one_error_line(capsys.readouterr().err)
    print(line)
    assert str(out) in line and ("not written" in line or "known_distance" in line)
    assert not out.exists()


def test_batch_into_an_unwritable_outdir_is_an_output_error():
    import shutil
    import tempfile

    from festvis.batch.layout import batch_lock

    top = Path(tempfile.mkdtemp(prefix="festvis-test-ro-"))  # pytest's tmp_path is 0700
    os.chmod(top, 0o755)
    ro = top / "out"
    ro.mkdir(mode=0o755)

    def body() -> str:
        try:
            with batch_lock(ro / "sub"):
                return "locked"
        except OutputError as exc:
            return f"OutputError: {exc}"

    try:
        message = run_forked(body, become_nobody)
        assert message.startswith("OutputError:") and str(ro / "sub") in message, message
        assert list(ro.iterdir()) == []
    finally:
        shutil.rmtree(top)


def test_a_signal_whose_interrupt_python_dropped_still_stops_the_command(tmp_path, capsys):
    """A signal that arrives while Python runs a callback it cannot raise from (an
    at-fork hook of a subprocess start, a finalizer) loses its exception there; the
    command must stop all the same before it puts an output in place, with its exit
    status and no traceback. Simulated with the handler called from a finalizer."""
    import argparse

    from festvis import cli
    from festvis.fileio import atomic_path

    class Finalized:
        def __del__(self):
            cli._on_signal(signal.SIGTERM, None)

    def run(args):
        Finalized()  # the handler's Terminated is dropped by Python here
        with atomic_path(tmp_path / "out.txt") as tmp:
            tmp.write_text("a finished output")
        return 0

    parser = argparse.ArgumentParser()
    parser.set_defaults(_run=run)
    original = cli.build_parser
    cli.build_parser = lambda: parser
    try:
        assert cli.main([]) == 143
    finally:
        cli.build_parser = original
    assert list(tmp_path.iterdir()) == []
    err = capsys.readouterr().err
    assert "terminated" in err and "Traceback" not in err
