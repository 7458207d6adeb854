"""ffmpeg habits: rational frame rates, --start/--end, WebM/VP9, -y/-n."""

from __future__ import annotations

import re
import shutil
import subprocess
from fractions import Fraction

import imageio.v3 as iio
import numpy as np
import pytest
from conftest import require_tool

from festvis.cli import main
from festvis.errors import UsageError
from festvis.render.probe import probe
from festvis.render.video import ffmpeg_exe
from festvis.visemes import fps_fraction, fps_text, parse_fps

PHO = "tests/data/mama.pho"          # 0.83 s
LONG = "tests/data/lampe.pho"


def _pts(path) -> list[float]:
    """Presentation times (s) of every video frame, as ffmpeg's showinfo prints them."""
    out = subprocess.run([ffmpeg_exe(), "-hide_banner", "-i", str(path), "-map", "0:v:0",
                          "-vf", "showinfo", "-f", "null", "-"], capture_output=True, text=True,
                         errors="replace", timeout=120)
    return [float(m) for m in re.findall(r"pts_time:\s*([0-9.]+)", out.stderr)]


def test_rates_are_read_as_ffmpeg_reads_them():
    assert fps_fraction(parse_fps("30000/1001")) == Fraction(30000, 1001)
    assert fps_fraction(parse_fps("ntsc")) == Fraction(30000, 1001)
    assert fps_fraction(parse_fps("24000/1001")) == Fraction(24000, 1001)
    assert fps_fraction(parse_fps("29.97")) == Fraction(2997, 100)   # as typed, as ffmpeg
    assert fps_fraction(parse_fps("25")) == 25
    assert fps_text(parse_fps("30000/1001")) == "30000/1001"
    assert fps_text(parse_fps("29.97")) == "29.97"
    assert fps_text(25.0) == "25"
    for bad in ("abc", "0", "1/0", "-25", "nan", "1e9"):
        with pytest.raises(UsageError):
            parse_fps(bad)


def test_a_bad_rate_is_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", PHO, "--fps", "30000/0", "-o", "x.mp4"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fps" in err[0] and "30000/1001" in err[0]


def test_readme_command_webm_at_ntsc_rate_and_a_time_range(tmp_path):
    """festvis render x.pho --fps 30000/1001 --start 0.5 --end 1.5 -o x.webm"""
    require_tool("mbrola", "the MBROLA synthesizer (apt: mbrola mbrola-de1)")
    pho = tmp_path / "x.pho"
    shutil.copy("tests/data/guten_tag_paper.pho", pho)
    out = tmp_path / "x.webm"
    assert main(["render", str(pho), "--mbrola", "de1", "--fps", "30000/1001", "--start",
                 "0.5", "--end", "1.5", "-o", str(out), "--size", "160x120"]) == 0
    info = probe(out)
    assert [s.codec for s in info.streams] == ["vp9", "opus"]
    pts = _pts(out)
    assert len(pts) == 30                     # frames 15 .. 44 of the whole at 30000/1001
    # frame j at j * 1001/30000 s (WebM stores milliseconds)
    assert np.allclose(pts, np.arange(30) * 1001 / 30000, atol=0.0011)
    assert abs(info.duration - 30 * 1001 / 30000) < 0.02


def test_mp4_keeps_the_exact_ntsc_time_base(tmp_path):
    out = tmp_path / "x.mp4"
    assert main(["-q", "render", PHO, "--fps", "30000/1001", "-o", str(out),
                 "--size", "64x48"]) == 0
    pts = _pts(out)
    assert len(pts) == round(0.83 * 30000 / 1001)
    steps = np.diff(pts)
    assert np.allclose(steps, 1001 / 30000, atol=2e-6)   # not 1/29.97 = 0.033367


def test_start_end_cut_the_frames_of_the_whole(tmp_path):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert main(["-q", "render", LONG, "-o", f"{whole}/", "--size", "64x48"]) == 0
    assert main(["-q", "render", LONG, "-o", f"{cut}/", "--size", "64x48", "--start", "0.2",
                 "--end", "0.6"]) == 0
    names = sorted(p.name for p in cut.iterdir())
    assert len(names) == 10                    # round(0.6*25) - round(0.2*25)
    for j, name in enumerate(names):
        a = iio.imread(cut / name)
        b = iio.imread(whole / f"frame_{5 + j:05d}.png")
        assert np.array_equal(a, b), name


def test_start_end_cut_the_audio_to_the_sample(tmp_path):
    from scipy.io import wavfile

    from festvis.model import load_model
    from festvis.render.animate import render_animation
    from festvis.render.video import Audio

    rate = 16000
    samples = np.zeros((rate * 2, 1), np.int16)
    samples[rate, 0] = 30000                   # a click at 1.0 s
    model = load_model()
    out = tmp_path / "v.mkv"
    render_animation(model, np.zeros((50, 6)), 25.0, out, audio=Audio(samples, rate),
                     start=0.6, end=1.4, quiet=True,
                     options=__import__("festvis.render", fromlist=["RenderOptions"])
                     .RenderOptions(size=(32, 24)))
    wav = tmp_path / "a.wav"
    subprocess.run([ffmpeg_exe(), "-v", "error", "-i", str(out), "-ac", "1", "-ar",
                    str(rate), str(wav)], check=True, timeout=60)
    _, back = wavfile.read(wav)
    assert abs(len(back) / rate - 0.8) < 0.07     # AAC pads to whole 1024-sample frames
    assert abs(int(np.argmax(np.abs(back))) / rate - 0.4) < 0.005   # the click, 0.4 s in


def test_range_errors(capsys):
    assert main(["render", PHO, "--start", "5", "-o", "x.mp4"]) == 2
    assert "is not before the end of the video" in capsys.readouterr().err
    assert main(["render", PHO, "--start", "0.5", "--end", "0.2", "-o", "x.mp4"]) == 2
    assert "--end 0.2: must be after --start" in capsys.readouterr().err


def test_n_never_replaces_and_y_does(tmp_path, capsys):
    out = tmp_path / "x.gif"
    out.write_bytes(b"keep me")
    assert main(["render", PHO, "-n", "-o", str(out), "--size", "32x24"]) == 2
    err = capsys.readouterr().err
    assert "already exists and -n says never to replace it" in err
    assert out.read_bytes() == b"keep me"
    assert main(["-q", "render", PHO, "-y", "-o", str(out), "--size", "32x24"]) == 0
    assert out.read_bytes()[:3] == b"GIF"
    assert main(["say", "Ja", "-n", "-o", str(out)]) == 2


def test_transparent_png_frames_composite_back_to_the_white_render(tmp_path):
    plain, clear = tmp_path / "plain", tmp_path / "clear"
    assert main(["-q", "render", PHO, "-o", f"{plain}/", "--size", "96x72", "--background",
                 "white"]) == 0
    assert main(["-q", "render", PHO, "-o", f"{clear}/", "--size", "96x72", "--background",
                 "transparent"]) == 0
    rgba = iio.imread(clear / "frame_00010.png")
    white = iio.imread(plain / "frame_00010.png").astype(float)
    assert rgba.shape == (72, 96, 4)
    a = rgba[..., 3:].astype(float) / 255.0
    assert rgba[0, 0, 3] == 0 and rgba[36, 48, 3] == 255     # corner clear, face opaque
    assert 0.2 < (a == 0).mean() < 0.9
    over_white = rgba[..., :3] * a + 255.0 * (1 - a)
    diff = np.abs(over_white - white)
    # exact but for FXAA's edge pass, which sees another contrast over black than over white
    assert np.mean(diff.max(axis=2) <= 3) > 0.98 and diff.max() <= 24


def test_transparent_webm_carries_an_alpha_channel(tmp_path):
    out = tmp_path / "clear.webm"
    assert main(["-q", "render", PHO, "-o", str(out), "--size", "96x72", "--background",
                 "transparent"]) == 0
    alpha = tmp_path / "alpha.png"
    subprocess.run([ffmpeg_exe(), "-v", "error", "-c:v", "libvpx-vp9", "-i", str(out),
                    "-vf", "alphaextract", "-frames:v", "1", str(alpha)], check=True,
                   timeout=60)
    plane = iio.imread(alpha)
    plane = plane if plane.ndim == 2 else plane[..., 0]
    assert plane[0, 0] < 10 and plane[36, 48] > 245


def test_transparent_mp4_is_refused_before_any_work(tmp_path, capsys):
    assert main(["render", PHO, "-o", str(tmp_path / "x.mp4"), "--background",
                 "transparent"]) == 2
    assert "transparent background needs PNG frames" in capsys.readouterr().err
    assert not (tmp_path / "x.mp4").exists()
