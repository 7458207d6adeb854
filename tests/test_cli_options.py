"""Command-line options the README promises, each checked on what it changes.

``--tier`` ignoring case, ``--debug`` (tracebacks) and ``-q`` (silence) before or
after the subcommand, the H.264 settings ``--crf``/``--preset``/``--threads`` read
back from the video's own encoder record, and ``say --rate``/``--pitch`` measured
on the speech.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from festvis.cli import main
from tests.conftest import REALDATA

DATA = Path(__file__).parent / "data"
MAUS = REALDATA / "textgrid/emuwebapp_K67MR003.TextGrid"
PROGRAM = (sys.executable, "-m", "festvis")


def _segments(capsys, *args) -> dict:
    assert main(["segments", *map(str, args), "--output-format", "json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_tier_names_are_matched_ignoring_case(capsys):
    exact = _segments(capsys, MAUS, "--tier", "MAU")
    assert len(exact["segments"]) > 10
    for spelling in ("mau", "Mau"):
        assert _segments(capsys, MAUS, "--tier", spelling)["segments"] == exact["segments"]
    # and by number, as Praat counts tiers (ORT, KAN, MAU)
    assert _segments(capsys, MAUS, "--tier", "3")["segments"] == exact["segments"]
    assert main(["segments", str(MAUS), "--tier", "nosuch"]) == 2
    assert "'MAU'" in capsys.readouterr().err  # names the tiers there are


# ------------------------------------------------------------- --debug and -q

def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*PROGRAM, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_debug_shows_the_traceback_of_a_user_error(tmp_path):
    args = ["segments", "missing.lab"]
    plain = _run(*args, cwd=tmp_path)
    assert plain.returncode == 2
    assert plain.stderr.count("\n") == 1 and "Traceback" not in plain.stderr
    assert "missing.lab" in plain.stderr
    debug = _run("--debug", *args, cwd=tmp_path)
    assert debug.returncode == 1  # the exception propagates out of the interpreter
    assert "Traceback (most recent call last)" in debug.stderr
    assert re.search(r"festvis\.errors\.\w+Error: .*missing\.lab", debug.stderr)


def test_quiet_silences_notes_and_progress(tmp_path):
    # render reports what it made (and notes) on standard error
    pho = tmp_path / "mama.pho"
    pho.write_text((DATA / "mama.pho").read_text(encoding="utf-8"), encoding="utf-8")
    args = ["render", str(pho), "-o", str(tmp_path / "x.gif"), "--size", "64x48",
            "--fps", "10"]
    loud = _run(*args, cwd=tmp_path)
    assert loud.returncode == 0 and loud.stderr.strip()  # it has something to say
    out = tmp_path / "x.gif"
    out.unlink()
    quiet = _run("-q", *args, cwd=tmp_path)
    assert quiet.returncode == 0
    assert quiet.stderr == "" and quiet.stdout == ""
    assert out.is_file()


# ------------------------------------------------------ --crf, --preset, --threads

def _x264_options(video: Path) -> dict[str, str]:
    """The settings x264 wrote into the stream (its SEI: ``x264 - core ... options: ...``)."""
    data = video.read_bytes()
    match = re.search(rb"x264 - core \d+.*? options: ([^\x00]*)", data)
    assert match, "no x264 settings in the stream"
    return dict(item.split("=", 1) for item in match.group(1).decode("ascii").split()
                if "=" in item)


def test_crf_preset_and_threads_reach_the_encoder(tmp_path):
    from festvis.render.probe import probe, read_frames

    runs = {"small": ["--crf", "40", "--preset", "ultrafast", "--threads", "1"],
            "fine": ["--crf", "12", "--preset", "slow", "--threads", "2"]}
    options, sizes, frames = {}, {}, {}
    for name, extra in runs.items():
        out = tmp_path / f"{name}.mp4"
        assert main(["-q", "render", str(DATA / "mama.pho"), "-o", str(out), "--size",
                     "96x72", "--fps", "10", *extra]) == 0
        options[name], sizes[name] = _x264_options(out), out.stat().st_size
        frames[name] = read_frames(out)
        info = probe(out)
        assert info.codecs("video") == ["h264"] and info.n_frames == len(frames[name])
    assert options["small"]["crf"] == "40.0" and options["fine"]["crf"] == "12.0"
    assert options["small"]["threads"] == "1" and options["fine"]["threads"] == "2"
    # ultrafast: no CABAC, one reference, diamond search; slow: CABAC, 5 references, hex
    assert (options["small"]["cabac"], options["small"]["ref"], options["small"]["me"]) == \
        ("0", "1", "dia")
    assert (options["fine"]["cabac"], options["fine"]["ref"], options["fine"]["me"]) == \
        ("1", "5", "hex")
    assert sizes["small"] < sizes["fine"]
    # the finer encoding is closer to the rendered frames: compare with lossless PNGs
    png = tmp_path / "png"
    assert main(["-q", "render", str(DATA / "mama.pho"), "-o", f"{png}/", "--size", "96x72",
                 "--fps", "10"]) == 0
    import imageio.v3 as iio

    truth = np.stack([iio.imread(p) for p in sorted(png.iterdir())]).astype(float)
    err = {name: np.abs(np.asarray(f, dtype=float) - truth).mean()
           for name, f in frames.items()}
    assert err["fine"] < err["small"]


def test_the_encoder_runs_on_one_thread_by_default(tmp_path):
    """One x264 thread unless --threads says otherwise: the same bytes on every machine
    (x264's own choice follows the number of cores)."""
    out = tmp_path / "default.mp4"
    assert main(["-q", "render", str(DATA / "mama.pho"), "-o", str(out), "--size", "96x72",
                 "--fps", "10"]) == 0
    assert _x264_options(out)["threads"] == "1"


@pytest.mark.parametrize("extra", [["--crf", "99"], ["--preset", "warp"],
                                   ["--threads", "-1"]])
def test_bad_encoder_settings_are_refused_before_rendering(tmp_path, extra):
    out = tmp_path / "x.mp4"
    done = _run("render", str(DATA / "mama.pho"), "-o", str(out), *extra, cwd=tmp_path)
    assert done.returncode == 2 and extra[0] in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert not out.exists()


# ---------------------------------------------------------- say --rate, --pitch

def _f0(samples: np.ndarray, rate: int) -> float:
    """Median F0 (Hz) over voiced 40 ms frames, by autocorrelation in 60-400 Hz."""
    x = samples.astype(float)
    n = int(0.04 * rate)
    level = np.sqrt(np.mean(x**2))
    f0 = []
    for start in range(0, len(x) - n, n):
        frame = x[start:start + n] - x[start:start + n].mean()
        if np.sqrt(np.mean(frame**2)) < level:  # the louder (voiced) frames only
            continue
        ac = np.correlate(frame, frame, "full")[n - 1:]
        lo, hi = int(rate / 400), int(rate / 60)
        lag = lo + int(np.argmax(ac[lo:hi]))
        if ac[lag] > 0.5 * ac[0]:
            f0.append(rate / lag)
    assert len(f0) >= 5
    return float(np.median(f0))


def test_say_rate_and_pitch_change_the_speech(tmp_path):
    text = "Heute ist ein schöner Tag in der Stadt"
    out = {}
    for name, extra in {"slow": ["--rate", "100"], "fast": ["--rate", "300"],
                        "low": ["--pitch", "10"], "high": ["--pitch", "90"]}.items():
        wav = tmp_path / f"{name}.wav"
        assert main(["-q", "say", text, "-o", str(tmp_path / f"{name}/"), "--size", "32x24",
                     "--fps", "5", "--wav", str(wav), *extra]) == 0
        rate, samples = wavfile.read(wav)
        out[name] = (rate, samples)
    seconds = {k: len(s) / r for k, (r, s) in out.items()}
    assert seconds["slow"] > 2.0 * seconds["fast"]  # 100 against 300 words per minute
    f0_low, f0_high = _f0(out["low"][1], out["low"][0]), _f0(out["high"][1], out["high"][0])
    assert f0_high > 1.3 * f0_low, (f0_low, f0_high)
