"""``festvis batch`` end to end: real TTS, real rendering, real ffmpeg output read back.

One 20-row manifest covers every condition and option; it is made once (module
fixture) and reused: rerun (nothing written), killed and resumed (byte-identical),
local process pool and Dask (byte-identical).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import require_module, require_tool
from scipy.io import wavfile

from festvis.cli import main
from festvis.render.probe import probe, read_frames
from festvis.resources import data_file

SIZE = "96x72"
FPS = "10"

ROWS = [
    # id, input, audio, head, coarticulation, viseme_map, view, size, fps, condition,
    # noise, snr_db, audio_from, seed, tts
    ("t_av", "Mama", "", "", "", "", "", SIZE, FPS, "av", "", "", "", "", ""),
    ("t_v", "Mama", "", "", "", "", "", SIZE, FPS, "v", "", "", "", "", ""),
    ("t_a", "Mama", "", "", "", "", "", SIZE, FPS, "a", "", "", "", "", ""),
    ("t_white", "Mama", "", "", "", "", "", SIZE, FPS, "av", "white", "0", "", "", "espeak"),
    ("t_ssn", "Oma", "", "", "", "", "", SIZE, FPS, "av", "speech-shaped", "-5", "", "7", ""),
    ("t_file", "Oma", "", "", "", "", "", SIZE, FPS, "av", "babble.wav", "5", "", "", ""),
    ("t_a_ssn", "Mama", "", "", "", "", "", SIZE, FPS, "a", "speech-shaped", "10", "", "", ""),
    ("ga_ba", "Ga", "", "", "", "", "", SIZE, FPS, "av", "", "", "ba", "", ""),
    ("ba", "Ba", "", "", "", "", "", SIZE, FPS, "av", "", "", "", "", ""),
    ("ga_ba_n", "Ga", "", "", "", "", "", SIZE, FPS, "av", "white", "3", "ba", "11", ""),
    ("p_profile", "Papa", "", "", "", "", "profile", SIZE, FPS, "av", "", "", "", "", ""),
    ("p_3q", "Papa", "", "", "", "", "three-quarter", "320x240", FPS, "av", "", "", "", "", ""),
    ("p_fps", "Papa", "", "", "", "", "", SIZE, "12.5", "av", "", "", "", "", ""),
    ("c_spline", "Mama", "", "", "spline", "", "", SIZE, FPS, "av", "", "", "", "", ""),
    ("c_linear", "Mama", "", "", "linear", "", "", SIZE, FPS, "v", "", "", "", "", ""),
    ("map_paper", "Mama", "", "", "", "paper", "", SIZE, FPS, "av", "", "", "", "", ""),
    ("map_file", "Mama", "", "", "", "maps/custom.toml", "", SIZE, FPS, "v", "", "", "", "",
     ""),
    ("model_file", "Mama", "", "head.npz", "", "", "", SIZE, FPS, "av", "", "", "", "", ""),
    ("pho_av", "mama.pho", "mama.wav", "", "", "", "", SIZE, FPS, "av", "white", "-3", "", "",
     ""),
    ("sub/txt_v", "words.txt", "", "", "", "", "", SIZE, FPS, "v", "", "", "", "", ""),
]
HEADER = ("id", "input", "audio", "head", "coarticulation", "viseme_map", "view", "size", "fps",
          "condition", "noise", "snr_db", "audio_from", "seed", "tts")


def _write_inputs(folder: Path) -> Path:
    """The manifest and the files it names, in ``folder``; returns the manifest."""
    from festvis.model import load_model  # noqa: F401 - the bundled head must exist
    from festvis.resources import asset_path

    folder.mkdir(parents=True, exist_ok=True)
    rate = 16000
    t = np.arange(int(0.56 * rate)) / rate
    voice = 0.3 * np.sin(2 * np.pi * 140 * t) * np.sin(np.pi * t / t[-1]) ** 2
    wavfile.write(folder / "mama.wav", rate, np.round(voice * 32767).astype(np.int16))
    (folder / "mama.pho").write_text("_ 60\nm 80\na: 150\nm 80\na 130\n_ 60\n", encoding="utf-8")
    rng = np.random.default_rng(0)
    babble = rng.standard_normal(int(0.3 * 22050)) * np.hanning(int(0.3 * 22050))
    wavfile.write(folder / "babble.wav", 22050, (0.2 * babble).astype(np.float32))
    (folder / "words.txt").write_text("Oma\n", encoding="utf-8")
    (folder / "maps").mkdir(exist_ok=True)
    shutil.copy(data_file("viseme_maps", "default"), folder / "maps" / "custom.toml")
    shutil.copy(asset_path("generic_head.npz"), folder / "head.npz")
    manifest = folder / "stimuli.csv"
    with manifest.open("w", newline="", encoding="utf-8-sig") as handle:
        writer = csv.writer(handle, lineterminator="\r\n")
        writer.writerow([*HEADER, "notes"])
        for row in ROWS:
            writer.writerow([*row, f"note for {row[0]}"])
    return manifest


def _tree(outdir: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``outdir``."""
    return {p.relative_to(outdir).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(outdir.rglob("*")) if p.is_file()}


#: A copy of the bundled head that every batch here uses by default (``--head``), so
#: that the tests compare like with like even if the bundled head is rebuilt meanwhile.
_HEAD: list[Path] = []


def _cli(*args: str, quiet: bool = True) -> list[str]:
    return [*(["--quiet"] if quiet else []), "batch", *args, "--head", str(_HEAD[0])]


def _batch(*args: str) -> int:
    return main(_cli(*args))


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """The 20-row batch made once, serially, with 3 presentation lists."""
    root = tmp_path_factory.mktemp("batch")
    manifest = _write_inputs(root / "inputs")
    _HEAD[:] = [manifest.parent / "head.npz"]
    outdir = root / "out"
    status = _batch(str(manifest), "-o", str(outdir), "--jobs", "1", "--lists", "3")
    return manifest, outdir, status


def _results(outdir: Path) -> dict[str, dict]:
    data = json.loads((outdir / "results.json").read_text(encoding="utf-8"))
    return {item["id"]: item for item in data["items"]}


def test_every_row_is_made(made):
    _manifest, outdir, status = made
    assert status == 0
    results = _results(outdir)
    assert list(results) == [r[0] for r in ROWS]
    assert all(item["status"] == "ok" for item in results.values())
    with (outdir / "results.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["id"] for r in rows] == [r[0] for r in ROWS]
    assert rows[0]["notes"] == "note for t_av"
    for row in rows:
        for role in ("video", "wav"):
            if row[role]:
                data = (outdir / row[role]).read_bytes()
                assert hashlib.sha256(data).hexdigest() == row[f"{role}_sha256"]
                assert len(data) == int(row[f"{role}_bytes"])
        assert row["festvis_version"] and len(row["config_hash"]) == 64
    assert (outdir / "sub" / "txt_v.mp4").is_file()


@pytest.mark.parametrize("row", ROWS, ids=[r[0] for r in ROWS])
def test_video_read_back(made, row):
    _, outdir, _ = made
    item = _results(outdir)[row[0]]
    info = probe(outdir / item["files"]["video"]["name"])
    width, height = (int(v) for v in row[7].split("x"))
    assert (info.width, info.height, info.pix_fmt) == (width, height, "yuv420p")
    assert [s.codec for s in info.streams if s.kind == "video"] == ["h264"]
    assert info.n_frames == item["frames"]
    assert item["frames"] == max(1, round(item["video_duration_s"] * float(row[8])))
    audio = [s for s in info.streams if s.kind == "audio"]
    if row[9] == "v":
        assert audio == [] and "wav" not in item["files"]
    else:
        assert [s.codec for s in audio] == ["aac"]
        rate, samples = wavfile.read(outdir / item["files"]["wav"]["name"])
        assert rate == item["sample_rate"]
        assert abs(len(samples) / rate - item["audio_duration_s"]) < 1e-6


def _clean_speech(row: tuple, inputs: Path, tmp: Path) -> np.ndarray:
    """The row's speech made independently of the batch (TTS again, or the WAV given).

    espeak-ng's output depends on what the process synthesized before, so the text is
    synthesized first thing in a new interpreter, as the batch does.
    """
    source = row
    if row[12]:
        source = next(r for r in ROWS if r[0] == row[12])
    if source[2]:
        _, data = wavfile.read(inputs / source[2])
    else:
        wav = tmp / "clean.wav"
        code = ("import sys; from festvis.tts import espeak; "
                "espeak.synthesize(sys.argv[1], wav_out=sys.argv[2])")
        subprocess.run([sys.executable, "-c", code, source[1], str(wav)], check=True)
        _, data = wavfile.read(wav)
    return data.astype(np.float64) / 32768.0


@pytest.mark.parametrize("row", [r for r in ROWS if r[10]], ids=[r[0] for r in ROWS if r[10]])
def test_written_wav_has_the_snr(made, row, tmp_path):
    manifest, outdir, _ = made
    item = _results(outdir)[row[0]]
    _, mix = wavfile.read(outdir / item["files"]["wav"]["name"])
    mix = mix.astype(np.float64) / 32768.0
    speech = _clean_speech(row, manifest.parent, tmp_path) * item["speech_gain"]
    assert mix.shape == speech.shape
    noise = mix - speech
    measured = 10 * np.log10(np.sum(speech**2) / np.sum(noise**2))
    assert abs(measured - float(row[11])) < 0.1
    assert abs(item["snr_db_measured"] - float(row[11])) < 0.1


def test_incongruent_pair_carries_the_other_rows_audio(made):
    _, outdir, _ = made
    assert (outdir / "ga_ba.wav").read_bytes() == (outdir / "ba.wav").read_bytes()
    assert (outdir / "ga_ba.mp4").read_bytes() != (outdir / "ba.mp4").read_bytes()
    results = _results(outdir)
    assert results["ga_ba"]["cell"] == "av+incongruent"
    assert results["ga_ba_n"]["cell"] == "av+white@3dB+incongruent"


def test_still_face_for_audio_only_condition(made):
    _, outdir, _ = made
    still = read_frames(outdir / "t_a.mp4").astype(int)
    moving = read_frames(outdir / "t_av.mp4").astype(int)
    assert np.abs(still - still[0]).max() <= 2
    assert np.abs(moving - moving[0]).max() > 40
    # the silent video shows the same articulation as the audiovisual one
    silent = read_frames(outdir / "t_v.mp4").astype(int)
    assert silent.shape == moving.shape and np.abs(silent - moving).mean() < 1.0


def test_views_differ(made):
    _, outdir, _ = made
    front = read_frames(outdir / "t_av.mp4")[0].astype(int)
    profile = read_frames(outdir / "p_profile.mp4")[0].astype(int)
    assert np.abs(front - profile).mean() > 5


def test_presentation_lists(made):
    _, outdir, _ = made
    lists = sorted((outdir / "lists").glob("list_*.csv"))
    assert [p.name for p in lists] == ["list_01.csv", "list_02.csv", "list_03.csv"]
    orders = []
    for path in lists:
        with path.open(encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
        assert sorted(r["id"] for r in rows) == sorted(r[0] for r in ROWS)
        for r in rows:
            assert (outdir / r["video"]).is_file()
        orders.append([r["id"] for r in rows])
    assert len({tuple(o) for o in orders}) == 3


def test_second_run_writes_nothing(made, capsys):
    manifest, outdir, _ = made
    before = {p: p.stat().st_mtime_ns for p in outdir.rglob("*") if p.is_file()}
    tree = _tree(outdir)
    capsys.readouterr()
    status = main(_cli(str(manifest), "-o", str(outdir), "--jobs", "1", "--lists", "3",
                       quiet=False))
    err = capsys.readouterr().err
    assert status == 0
    assert "20 items: 0 made, 20 up to date, 0 failed" in err
    assert all(p.stat().st_mtime_ns == m for p, m in before.items())
    assert _tree(outdir) == tree


def _items_made_while_running(outdir: Path) -> int:
    """Count the finished items in ``outdir`` while a batch is writing into it.

    ``os.walk`` skips a folder that vanishes while it is being listed (the video
    writer removes its working folder when a video is done), where ``Path.rglob``
    would raise FileNotFoundError.
    """
    return sum(name.endswith(".item.json") for _, _, names in os.walk(outdir) for name in names)


def test_killed_batch_resumes_to_identical_outputs(made, tmp_path):
    manifest, reference, _ = made
    outdir = tmp_path / "out"
    cmd = [sys.executable, "-m", "festvis",
           *_cli(str(manifest), "-o", str(outdir), "--jobs", "1", "--lists", "3")]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline and proc.poll() is None:
        done = _items_made_while_running(outdir)
        if done >= len(ROWS) // 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the batch ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert 0 < len(list(outdir.rglob("*.item.json"))) < len(ROWS)
    assert not (outdir / "results.csv").exists()
    status = _batch(str(manifest), "-o", str(outdir), "--jobs", "1", "--lists", "3")
    assert status == 0
    assert _tree(outdir) == _tree(reference)


def _small_manifest(folder: Path, made_inputs: Path, ids: tuple[str, ...]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("babble.wav", "mama.wav", "mama.pho"):
        shutil.copy(made_inputs / name, folder / name)
    manifest = folder / "stimuli.csv"
    with manifest.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow([*HEADER, "notes"])
        for row in ROWS:
            if row[0] in ids:
                writer.writerow([*row, f"note for {row[0]}"])
    return manifest


PARALLEL_IDS = ("t_ssn", "t_file", "ba", "ga_ba_n", "pho_av", "p_3q")


def test_local_process_pool_gives_identical_files(made, tmp_path):
    manifest, reference, _ = made
    small = _small_manifest(tmp_path / "in", manifest.parent, PARALLEL_IDS)
    outdir = tmp_path / "out"
    assert _batch(str(small), "-o", str(outdir), "--jobs", "2") == 0
    for item_id in PARALLEL_IDS:
        for suffix in (".mp4", ".wav", ".item.json"):
            assert (outdir / f"{item_id}{suffix}").read_bytes() == \
                (reference / f"{item_id}{suffix}").read_bytes()


def test_dask_cluster_gives_identical_files(made, tmp_path):
    require_module("distributed", "dask")
    import distributed
    manifest, reference, _ = made
    ids = ("t_white", "ga_ba", "ba")
    small = _small_manifest(tmp_path / "in", manifest.parent, ids)
    outdir = tmp_path / "out"
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       protocol="tcp", host="127.0.0.1", dashboard_address=None)
    with cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        status = _batch(str(small), "-o", str(outdir), "--scheduler", cluster.scheduler_address)
    assert status == 0
    for item_id in ids:
        for suffix in (".mp4", ".wav", ".item.json"):
            assert (outdir / f"{item_id}{suffix}").read_bytes() == \
                (reference / f"{item_id}{suffix}").read_bytes()


def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    require_module("distributed", "dask")
    from festvis.batch.executors import run_dask
    from festvis.errors import ToolError

    with pytest.raises(ToolError, match="cannot reach the Dask scheduler"):
        run_dask([], tmp_path, lambda *a: None, scheduler="tcp://127.0.0.1:9",
                 connect_timeout=1.0)


def test_failing_rows_do_not_stop_the_others(made, tmp_path, capsys):
    manifest, reference, _ = made
    folder = tmp_path / "in"
    small = _small_manifest(folder, manifest.parent, ("ba", "pho_av"))
    (folder / "bad.pho").write_text("_ 50\nm 80\nQQ 100\n_ 50\n", encoding="utf-8")
    shutil.copy(folder / "mama.pho", folder / "lonely.pho")  # no lonely.wav beside it
    with small.open("a", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["../escape", "Ba", *[""] * 13, ""])
        writer.writerow(["unknown_phone", "bad.pho", "mama.wav", *[""] * 4, SIZE, FPS, "av",
                         *[""] * 5, ""])
        writer.writerow(["no_audio", "lonely.pho", *[""] * 5, SIZE, FPS, "av", *[""] * 5, ""])
        writer.writerow(["bad_snr", "Ba", *[""] * 8, "white", "loud", *[""] * 3, ""])
    outdir = tmp_path / "out"
    capsys.readouterr()
    status = main(_cli(str(small), "-o", str(outdir), "--jobs", "1", quiet=False))
    err = capsys.readouterr().err
    assert status == 1
    assert "6 items: 2 made, 0 up to date, 4 failed" in err
    assert f"{small}:4: failed: id '../escape'" in err and "outside" in err
    assert f"{small}:5: failed:" in err and "QQ" in err
    assert f"{small}:7: failed: column 'snr_db'" in err
    results = _results(outdir)
    assert [results[i]["status"] for i in ("ba", "pho_av")] == ["ok", "ok"]
    assert results["no_audio"]["status"] == "failed" and "needs audio" in \
        results["no_audio"]["error"]
    assert (outdir / "ba.mp4").read_bytes() == (reference / "ba.mp4").read_bytes()
    # nothing of the failed items, nothing outside OUTDIR
    assert not (tmp_path / "escape.mp4").exists()
    assert not list(outdir.glob("unknown_phone*")) and not list(outdir.glob("no_audio*"))


def test_changed_row_or_damaged_file_is_made_again(made, tmp_path, capsys):
    manifest, _, _ = made
    folder = tmp_path / "in"
    small = _small_manifest(folder, manifest.parent, ("ba", "t_white"))
    outdir = tmp_path / "out"
    assert _batch(str(small), "-o", str(outdir), "--jobs", "1") == 0
    first = _tree(outdir)
    text = small.read_text(encoding="utf-8").replace(",white,0,", ",white,6,")
    small.write_text(text, encoding="utf-8")
    (outdir / "ba.wav").write_bytes(b"damaged")
    capsys.readouterr()
    assert main(_cli(str(small), "-o", str(outdir), "--jobs", "1", quiet=False)) == 0
    assert "2 made, 0 up to date" in capsys.readouterr().err
    second = _tree(outdir)
    assert second["ba.wav"] == first["ba.wav"] and second["ba.mp4"] == first["ba.mp4"]
    assert second["t_white.wav"] != first["t_white.wav"]
    assert _results(outdir)["t_white"]["params"]["snr_db"] == 6.0


def test_festival_row(made, tmp_path):
    require_tool("festival")
    folder = tmp_path / "in"
    folder.mkdir()
    manifest = folder / "f.csv"
    manifest.write_text("id,input,tts,size,fps,noise,snr_db\n"
                        "fest,hello,festival,96x72,10,white,0\n", encoding="utf-8")
    outdir = tmp_path / "out"
    assert main(["--quiet", "batch", str(manifest), "-o", str(outdir), "--jobs", "1"]) == 0
    item = _results(outdir)["fest"]
    assert item["params"]["model"] is None and len(item["params"]["model_sha256"]) == 64
    assert item["params"]["video"]["tts"] == "festival"
    info = probe(outdir / "fest.mp4")
    assert info.n_frames == item["frames"] and info.audio_rate == item["sample_rate"]
    assert abs(item["snr_db_measured"]) < 0.1


def test_check_writes_nothing(made, tmp_path, capsys):
    manifest, _, _ = made
    outdir = tmp_path / "out"
    capsys.readouterr()
    assert main(_cli(str(manifest), "-o", str(outdir), "--check", quiet=False)) == 0
    assert "20 to make" in capsys.readouterr().err
    assert not outdir.exists()
