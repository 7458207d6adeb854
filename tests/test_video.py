"""The video writer: MP4 with audio, GIF, PNG frames, the timeline, atomic output.

Every written file is read back with the bundled ffmpeg (streams, codecs, frame
count, durations, decoded frames and audio).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from festvis.errors import InputError, UsageError
from festvis.render.probe import probe, read_audio_track, read_frames
from festvis.render.video import (
    FrameWriter,
    fit_audio,
    output_kind,
    plan_timeline,
    read_audio,
    write_frames,
)

W, H = 96, 64
FPS = 25.0


def tone(path: Path, seconds: float, rate: int = 16000, freq: float = 440.0) -> Path:
    t = np.arange(round(seconds * rate)) / rate
    wavfile.write(path, rate, (0.5 * np.sin(2 * np.pi * freq * t) * 32767).astype(np.int16))
    return path


def frames(n: int) -> list[np.ndarray]:
    """Distinct frames: a grey level ramp and a white square moving right."""
    out = []
    for k in range(n):
        f = np.full((H, W, 3), 40 + (k * 5) % 150, np.uint8)
        x = (k * 3) % (W - 16)
        f[24:40, x:x + 16] = 250
        out.append(f)
    return out


# ---- timeline -----------------------------------------------------------------------------


def test_timeline_rules():
    t = plan_timeline(1.99, 25)
    assert t.n_frames == 50 and t.duration == 2.0 and t.audio_duration is None
    assert plan_timeline(0.0, 25).n_frames == 1  # never an empty video
    # audio longer: the video follows the audio
    t = plan_timeline(1.0, 25, 1.5)
    assert t.n_frames == 38 and t.mismatch == pytest.approx(0.5)
    assert "holds its last pose" in t.describe_mismatch()
    # segments longer: the video follows the segments, the audio is padded
    t = plan_timeline(2.0, 25, 1.0)
    assert t.n_frames == 50 and "padded with silence" in t.describe_mismatch()
    # within one frame: no complaint
    assert plan_timeline(1.0, 25, 1.03).describe_mismatch() is None
    with pytest.raises(UsageError):
        plan_timeline(1.0, 0)


def test_fit_audio_pads_and_trims(tmp_path):
    audio = read_audio(tone(tmp_path / "a.wav", 1.0))
    assert audio.rate == 16000 and audio.samples.shape == (16000, 1)
    longer = fit_audio(audio, 1.5)
    assert len(longer.samples) == 24000 and not longer.samples[16000:].any()
    shorter = fit_audio(audio, 0.5)
    assert np.array_equal(shorter.samples, audio.samples[:8000])


def test_read_audio_errors(tmp_path):
    with pytest.raises(InputError, match="no such audio file"):
        read_audio(tmp_path / "missing.wav")
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"RIFF0000WAVEjunk")
    with pytest.raises(InputError, match=r"bad\.wav"):
        read_audio(bad)
    text = tmp_path / "notes.txt"
    text.write_text("not audio")
    with pytest.raises(InputError, match="not an audio file"):
        read_audio(text)


def test_output_kind(tmp_path):
    assert output_kind("a.mp4") == "video" and output_kind("a.MOV") == "video"
    assert output_kind("a.gif") == "gif"
    assert output_kind("frames/") == "png" and output_kind(tmp_path) == "png"
    assert output_kind(tmp_path / "frames") == "png"
    with pytest.raises(UsageError, match="cannot write"):
        output_kind("a.avi.txt")


# ---- MP4 ------------------------------------------------------------------------------------


def test_mp4_with_audio_reads_back(tmp_path):
    wav = tone(tmp_path / "speech.wav", 1.23)
    t = plan_timeline(1.2, FPS, 1.23)
    out = tmp_path / "out.mp4"
    write_frames(out, frames(t.n_frames), fps=FPS, size=(W, H), audio=wav, n_frames=t.n_frames)
    info = probe(out)
    assert [s.kind for s in info.streams] == ["video", "audio"]
    assert info.codecs("video") == ["h264"] and info.codecs("audio") == ["aac"]
    assert info.pix_fmt == "yuv420p" and (info.width, info.height) == (W, H)
    assert info.fps == FPS
    assert info.n_frames == t.n_frames == 31
    assert info.video_duration == pytest.approx(t.duration)
    # the audio track lasts as long as the video (to within an AAC frame)
    assert info.audio_duration == pytest.approx(t.duration, abs=1024 / 16000)
    assert info.duration == pytest.approx(t.duration, abs=0.05)
    # the frames are the ones written (H.264 is lossy, but not that lossy)
    back = read_frames(out)
    assert back.shape == (31, H, W, 3)
    err = np.abs(back.astype(int) - np.array(frames(31)).astype(int))
    assert err.mean() < 3
    # the sound is the tone, not silence
    audio = read_audio_track(out)
    assert np.sqrt(np.mean(audio[:16000] ** 2)) > 0.2
    spectrum = np.abs(np.fft.rfft(audio[:16000]))  # 1 s: bins are 1 Hz apart
    assert abs(int(np.argmax(spectrum)) - 440) < 5


def test_mp4_audio_padded_when_segments_are_longer(tmp_path):
    wav = tone(tmp_path / "short.wav", 0.6)
    t = plan_timeline(1.0, FPS, 0.6)
    assert t.n_frames == 25
    out = tmp_path / "padded.mp4"
    write_frames(out, frames(t.n_frames), fps=FPS, size=(W, H), audio=wav, n_frames=t.n_frames)
    info = probe(out)
    assert info.n_frames == 25
    assert info.audio_duration == pytest.approx(1.0, abs=0.07)
    audio = read_audio_track(out)
    assert np.abs(audio[: int(0.5 * 16000)]).max() > 0.3     # the tone
    assert np.abs(audio[int(0.7 * 16000):]).max() < 0.02     # then silence


def test_mp4_audio_muxed_after_the_frames_when_count_unknown(tmp_path):
    wav = tone(tmp_path / "a.wav", 2.0)
    out = tmp_path / "late.mkv"
    write_frames(out, frames(20), fps=FPS, size=(W, H), audio=wav)
    info = probe(out)
    assert info.n_frames == 20 and info.codecs("audio") == ["aac"]
    assert info.audio_duration == pytest.approx(0.8, abs=0.07)  # trimmed to the video


def test_silent_video(tmp_path):
    out = tmp_path / "silent.mp4"
    write_frames(out, frames(10), fps=10, size=(W, H))
    info = probe(out)
    assert [s.kind for s in info.streams] == ["video"] and info.n_frames == 10
    assert info.audio_samples is None


def test_mp4_needs_even_size(tmp_path):
    with pytest.raises(UsageError, match="even width and height"):
        FrameWriter(tmp_path / "odd.mp4", fps=25, size=(95, 64))


# ---- GIF and PNG --------------------------------------------------------------------------


def test_gif_frames_and_timing(tmp_path):
    from PIL import Image

    out = tmp_path / "anim.gif"
    with FrameWriter(out, fps=30, size=(W, H), audio=tone(tmp_path / "a.wav", 0.5)) as w:
        for f in frames(15):
            w.append(f)
    assert any("no sound" in n for n in w.notes)
    back = read_frames(out)
    assert back.shape[0] == 15
    with Image.open(out) as im:
        delays = []
        for k in range(im.n_frames):
            im.seek(k)
            delays.append(im.info["duration"])
    # delays are whole centiseconds, but the cumulative timing follows 30 fps
    assert all(d % 10 == 0 for d in delays)
    starts = np.cumsum([0, *delays[:-1]])
    assert np.abs(starts - np.arange(15) * 1000 / 30).max() <= 5


def test_png_sequence_is_lossless(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "frames"
    src = frames(7)
    write_frames(out, src, fps=FPS, size=(W, H))
    names = sorted(p.name for p in out.iterdir())
    assert names == [f"frame_{k:05d}.png" for k in range(7)]
    for k, name in enumerate(names):
        assert np.array_equal(iio.imread(out / name), src[k])
    # writing again replaces the old frames
    write_frames(out, src[:3], fps=FPS, size=(W, H))
    assert len(list(out.iterdir())) == 3


def test_png_refuses_to_replace_a_foreign_directory(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(UsageError, match="refusing"):
        write_frames(out, frames(2), fps=FPS, size=(W, H))
    assert (out / "thesis.tex").read_text() == "precious"


# ---- atomic output --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["out.mp4", "out.gif", "outdir"])
def test_failed_write_leaves_nothing(tmp_path, name):
    target = tmp_path / name
    with pytest.raises(RuntimeError, match="renderer broke"), \
            FrameWriter(target, fps=FPS, size=(W, H)) as w:
        w.append(frames(1)[0])
        raise RuntimeError("renderer broke")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary files left behind


def test_failed_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "keep.mp4"
    target.write_bytes(b"old video")
    with pytest.raises(ValueError, match="frame must be"), \
            FrameWriter(target, fps=FPS, size=(W, H)) as w:
        w.append(np.zeros((10, 10, 3), np.uint8))
    assert target.read_bytes() == b"old video"


def test_encoder_threads_setting_is_reproducible(tmp_path):
    from festvis.render.video import EncoderSettings

    outs = []
    for k in range(2):
        out = tmp_path / f"t{k}.mp4"
        write_frames(out, frames(12), fps=FPS, size=(W, H),
                     encoder=EncoderSettings(threads=1, preset="medium"))
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    assert probe(tmp_path / "t0.mp4").n_frames == 12


def test_aac_coder_setting_is_applied_and_keeps_the_sound(tmp_path):
    """EncoderSettings.aac_coder (default "fast", ffmpeg's own "twoloop") reaches the
    AAC encoder: other bytes, both sounds the soundtrack within 20 dB."""
    from festvis.render.video import EncoderSettings

    wav = tone(tmp_path / "tone.wav", 12 / FPS)
    source = wavfile.read(wav)[1] / 32767
    data = []
    for coder in ("fast", "twoloop"):
        out = tmp_path / f"{coder}.mp4"
        write_frames(out, frames(12), fps=FPS, size=(W, H), audio=wav,
                     encoder=EncoderSettings(aac_coder=coder))
        data.append(out.read_bytes())
        sound = read_audio_track(out)
        n = min(len(source), len(sound)) - 800  # the last block may fade
        error = source[:n] - sound[:n]
        assert 10 * np.log10((source[:n] ** 2).sum() / (error ** 2).sum()) > 20
    assert data[0] != data[1]
    assert EncoderSettings().aac_coder == "fast"


def test_subpixel_refinement_setting_is_applied_and_keeps_fidelity(tmp_path):
    """EncoderSettings.subme (default 1, veryfast's own 2) reaches x264: other bytes,
    the same fidelity to the frames; None is the preset's own; the command line keeps it
    only with the default preset."""
    import argparse

    from festvis.commands._render import add_video_arguments, encoder_from_args
    from festvis.render.video import EncoderSettings

    src = np.array(frames(12)).astype(int)
    errors, data = [], []
    for subme in (1, None):
        out = tmp_path / f"s{subme}.mp4"
        write_frames(out, frames(12), fps=FPS, size=(W, H),
                     encoder=EncoderSettings(threads=1, subme=subme))
        data.append(out.read_bytes())
        errors.append(np.abs(read_frames(out).astype(int) - src).mean())
    assert data[0] != data[1]
    assert abs(errors[0] - errors[1]) < 0.5 and max(errors) < 3
    parser = argparse.ArgumentParser()
    add_video_arguments(parser)
    assert encoder_from_args(parser.parse_args([])).subme == 1
    assert encoder_from_args(parser.parse_args(["--preset", "medium"])).subme is None
