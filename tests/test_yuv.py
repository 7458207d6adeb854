"""Frames in yuv420p: the NumPy conversion against ffmpeg's, the GPU pass against the
NumPy conversion, and the videos festvis writes (issue 16: ffmpeg no longer converts)."""

from __future__ import annotations

import dataclasses
import subprocess

import numpy as np
import pytest

from festvis.errors import UsageError
from festvis.model import load_model
from festvis.render import RenderOptions, iter_frames
from festvis.render.animate import encoder_pixel_format, model_scene, render_animation
from festvis.render.base import create_renderer
from festvis.render.probe import probe, read_frames
from festvis.render.video import FrameWriter, ffmpeg_exe
from festvis.render.yuv import frame_shape, rgb_to_yuv420p, yuv420p_planes, yuv420p_shape


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def poses(model):
    rng = np.random.default_rng(11)
    return np.vstack([np.zeros(6), np.asarray(model.viseme_alpha)[rng.integers(0, 20, 3)]])


def ffmpeg_yuv420p(frames: np.ndarray) -> np.ndarray:
    """ffmpeg's own conversion (swscale, as for RGB piped into the encoder) of (N, H, W, 3)."""
    n, height, width, _ = frames.shape
    out = subprocess.run(
        [ffmpeg_exe(), "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s",
         f"{width}x{height}", "-i", "-", "-f", "rawvideo", "-pix_fmt", "yuv420p", "-"],
        input=frames.tobytes(), capture_output=True, check=True).stdout
    return np.frombuffer(out, dtype=np.uint8).reshape(n, *yuv420p_shape((width, height)))


def test_numpy_conversion_is_ffmpegs_within_its_chroma_filter(model, poses):
    """rgb_to_yuv420p is BT.601 limited range as ffmpeg converts RGB by default: on the
    bundled head the luma is the same within one level (0.24 % of the samples differ;
    measured), the chroma within two levels on 6.1 % of the samples (ffmpeg filters the
    chroma rows with a bicubic kernel, festvis takes the 2x2 mean)."""
    frames = np.stack(list(iter_frames(model, poses, RenderOptions(size=(320, 240)))))
    ours = np.stack([rgb_to_yuv420p(f) for f in frames]).astype(int)
    theirs = ffmpeg_yuv420p(frames).astype(int)
    luma = np.abs(ours[:, :240] - theirs[:, :240])
    chroma = np.abs(ours[:, 240:] - theirs[:, 240:])
    assert luma.max() <= 1 and (luma > 0).mean() < 0.01
    assert chroma.max() <= 3 and (chroma > 0).mean() < 0.10
    assert (chroma > 0).any()  # not ffmpeg's filter, and the test can tell


def test_planes_and_shapes():
    rgb = np.zeros((4, 8, 3), dtype=np.uint8)
    rgb[:, :, 0] = 255  # pure red
    rgb[2:, 4:] = 255  # one white quarter
    yuv = rgb_to_yuv420p(rgb)
    assert yuv.shape == yuv420p_shape((8, 4)) == frame_shape((8, 4), "yuv420p") == (6, 8)
    y, cb, cr = yuv420p_planes(yuv, (8, 4))
    assert y.shape == (4, 8) and cb.shape == cr.shape == (2, 4)
    assert y[0, 0] == 81 and y[3, 7] == 235  # BT.601: red at 81, white at 235
    assert (cb[0, 0], cr[0, 0]) == (90, 240) and (cb[1, 3], cr[1, 3]) == (128, 128)
    with pytest.raises(ValueError):
        rgb_to_yuv420p(np.zeros((3, 8, 3), dtype=np.uint8))  # odd height
    with pytest.raises(ValueError):
        frame_shape((8, 4), "nv12")


@pytest.mark.parametrize("antialias", ["fxaa", "none", "msaa"])
def test_gpu_pass_is_the_numpy_conversion(model, poses, antialias):
    """The moderngl renderer's yuv420p pass gives the bytes of rgb_to_yuv420p of its own
    RGB frame, to within one level on a few samples in a million (float rounding at a
    half level), in every view; at a width that is no multiple of 4 the renderer's RGB
    frames are converted in NumPy: the very same bytes."""
    for view, size in (("front", (640, 480)), ("profile", (320, 240)),
                       ("three-quarter", (322, 240))):
        options = RenderOptions(size=size, view=view, antialias=antialias)
        rgb = list(iter_frames(model, poses, options))
        yuv = list(iter_frames(model, poses, options, pixel_format="yuv420p"))
        for a, b in zip(rgb, yuv, strict=True):
            assert b.shape == yuv420p_shape(size) and b.dtype == np.uint8
            diff = np.abs(rgb_to_yuv420p(a).astype(int) - b.astype(int))
            assert diff.max() <= 1 and (diff > 0).mean() < 1e-5
            if size[0] % 4:
                assert not diff.any()


def test_yuv_needs_an_even_size(model):
    scene = model_scene(model, RenderOptions(size=(320, 240)))
    with pytest.raises(UsageError, match="even"):
        dataclasses.replace(scene, size=(321, 240), pixel_format="yuv420p")
    with pytest.raises(UsageError, match="pixel_format"):
        dataclasses.replace(scene, pixel_format="rgba")
    with create_renderer(dataclasses.replace(scene, pixel_format="yuv420p")) as renderer:
        assert renderer.native_formats((320, 240)) == ("rgb24", "yuv420p")
        assert renderer.native_formats((322, 240)) == ("rgb24",)


def test_which_outputs_get_yuv_frames():
    options = RenderOptions(size=(320, 240))
    assert encoder_pixel_format(options, "video") == "yuv420p"
    assert encoder_pixel_format(options, "png") == "rgb24"
    assert encoder_pixel_format(options, "gif") == "rgb24"
    assert encoder_pixel_format(RenderOptions(size=(322, 240)), "video") == "rgb24"
    assert encoder_pixel_format(dataclasses.replace(options, transparent=True),
                                "video") == "rgb24"


def test_writer_takes_yuv_frames_for_video_only(tmp_path):
    with pytest.raises(ValueError, match="yuv420p"):
        FrameWriter(tmp_path / "frames", fps=25, size=(64, 48), pixel_format="yuv420p")
    out = tmp_path / "grey.mp4"
    with FrameWriter(out, fps=25, size=(64, 48), pixel_format="yuv420p") as writer:
        with pytest.raises(ValueError, match=r"\(72, 64\)"):
            writer.append(np.zeros((48, 64, 3), dtype=np.uint8))
        for level in (16, 126, 235):
            frame = np.full((72, 64), 128, dtype=np.uint8)
            frame[:48] = level  # grey: Y = level, no colour
            writer.append(frame)
    back = read_frames(out).astype(int)
    assert back.shape == (3, 48, 64, 3)
    # limited-range Y 16, 126, 235 decodes to RGB 0, 128, 255
    assert np.abs(back.mean(axis=(1, 2, 3)) - [0, 128, 255]).max() < 1.5


def test_video_is_the_rgb_pipelines_within_the_chroma_filter(model, tmp_path):
    """A video rendered through the GPU conversion decodes to the frames the RGB pipeline
    (ffmpeg converting) gave, within what the 2x2 chroma mean against ffmpeg's bicubic
    filter and x264 allow (measured on the bundled head: mean 0.44 levels, 99th percentile
    5, 99.9th 8, at most 20 where x264 places an edge's error elsewhere)."""
    rng = np.random.default_rng(2)
    alpha = np.repeat(np.asarray(model.viseme_alpha)[rng.integers(0, 20, 5)], 5, axis=0)
    options = RenderOptions(size=(320, 240), blinks=False)
    yuv = tmp_path / "yuv.mp4"
    render_animation(model, alpha, 25, yuv, options=options, quiet=True, processes=1)
    rgb = tmp_path / "rgb.mp4"
    with FrameWriter(rgb, fps=25, size=(320, 240)) as writer:  # ffmpeg converts
        for frame in iter_frames(model, alpha, options):
            writer.append(frame)
    assert probe(yuv).pix_fmt == "yuv420p"
    a, b = read_frames(yuv).astype(int), read_frames(rgb).astype(int)
    assert a.shape == b.shape == (25, 240, 320, 3)
    diff = np.abs(a - b)
    assert diff.mean() < 1.0
    assert np.percentile(diff, 99) <= 6 and np.percentile(diff, 99.9) <= 10
    assert diff.any()  # the two paths did differ (so the test compares two things)
