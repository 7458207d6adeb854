"""Frames as the H.264 encoder takes them: RGB to yuv420p (BT.601, limited range).

x264 encodes planar YUV 4:2:0. Given RGB frames, ffmpeg converts them itself (swscale):
on this project's 2-core machine ffmpeg spent 4.7-5.1 ms of CPU on a 640x480 frame given
RGB and 3.3-4.0 ms given yuv420p (the bundled head, x264 ``veryfast``; a shared
machine), and a yuv420p frame is half the bytes through the pipe. The moderngl renderer
therefore converts on the GPU (llvmpipe: one shader pass,
:data:`festvis.render.moderngl_backend.YUV_SHADERS`; 0.81 ms with its read-back, against
0.51 ms for reading the frame back as RGB) when the frames go to a video;
:func:`rgb_to_yuv420p` is the same conversion in NumPy, for the other backends and as
the reference the tests hold the shader to.

The conversion is the one ffmpeg applies to RGB input by default: BT.601 coefficients,
limited ("TV") range, Y in 16..235 and Cb, Cr in 16..240 around 128::

    Y  = 16  + 219/255 * ( 0.299    R + 0.587    G + 0.114    B)
    Cb = 128 + 224/255 * (-0.168736 R - 0.331264 G + 0.5      B)
    Cr = 128 + 224/255 * ( 0.5      R - 0.418688 G - 0.081312 B)

with R, G, B in 0..255, each rounded to the nearest level. Chroma is the mean of each
2x2 block of pixels (sited between them, as MPEG-1 and JPEG do). ffmpeg's swscale
filters the chroma rows with a 6-tap bicubic kernel instead of the 2x2 mean: on the
bundled head's frames 94-95 % of the chroma samples come out the same and the rest
differ by 1-2 levels (of 224), and the luma is the same within one level (0.24 % of the
samples); ``tests/test_yuv.py`` states the difference on the decoded video.

The layout of a frame (``(H * 3 // 2, W)`` uint8, :func:`yuv420p_shape`): H rows of Y,
then the Cb plane ((H/2) x (W/2), two of its rows to a row of the array), then Cr.
"""

from __future__ import annotations

import numpy as np

#: Pixel formats a renderer can be asked for (:attr:`festvis.render.scene.Scene.pixel_format`).
PIXEL_FORMATS = ("rgb24", "yuv420p")

#: Luma and chroma weights of R, G, B in 0..1 (BT.601, limited range), in levels / 255.
Y_RGB = np.array([0.299, 0.587, 0.114]) * (219.0 / 255.0)
CB_RGB = np.array([-0.168736, -0.331264, 0.5]) * (224.0 / 255.0)
CR_RGB = np.array([0.5, -0.418688, -0.081312]) * (224.0 / 255.0)
#: Offsets of Y and of Cb, Cr, in levels.
Y_OFFSET, C_OFFSET = 16.0, 128.0


def yuv420p_shape(size: tuple[int, int]) -> tuple[int, int]:
    """The (rows, columns) of a yuv420p frame of ``size`` = (width, height) px."""
    width, height = size
    return (height * 3 // 2, width)


def frame_shape(size: tuple[int, int], pixel_format: str = "rgb24") -> tuple[int, ...]:
    """The array shape of one frame of ``size`` = (width, height) in ``pixel_format``."""
    width, height = size
    if pixel_format == "yuv420p":
        return yuv420p_shape(size)
    if pixel_format == "rgb24":
        return (height, width, 3)
    raise ValueError(f"pixel format must be one of {', '.join(PIXEL_FORMATS)}, "
                     f"got {pixel_format!r}")


def rgb_to_yuv420p(frame: np.ndarray) -> np.ndarray:
    """Convert an (H, W, 3) uint8 RGB frame (H and W even) to a yuv420p frame.

    Returns
    -------
    numpy.ndarray
        (H * 3 // 2, W) uint8: the Y plane, then Cb and Cr at half the width and height
        (see the module docstring).
    """
    rgb = np.asarray(frame)
    height, width = rgb.shape[:2]
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8 or height % 2 or width % 2:
        raise ValueError(f"expected an (H, W, 3) uint8 frame with even H and W, got "
                         f"{rgb.shape} {rgb.dtype}")
    out = np.empty(yuv420p_shape((width, height)), dtype=np.uint8)
    luma, cb, cr = yuv420p_planes(out, (width, height))
    luma[:] = np.clip(np.rint(Y_OFFSET + rgb @ Y_RGB), 0, 255)
    block = rgb.reshape(height // 2, 2, width // 2, 2, 3).mean(axis=(1, 3))
    for plane, weights in ((cb, CB_RGB), (cr, CR_RGB)):
        plane[:] = np.clip(np.rint(C_OFFSET + block @ weights), 0, 255)
    return out


def yuv420p_planes(frame: np.ndarray, size: tuple[int, int]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (H, W) Y, (H/2, W/2) Cb and (H/2, W/2) Cr planes of a yuv420p frame (views)."""
    width, height = size
    flat = np.asarray(frame).reshape(-1)
    quarter = width * height // 4
    y = flat[:width * height].reshape(height, width)
    cb = flat[width * height:width * height + quarter].reshape(height // 2, width // 2)
    cr = flat[width * height + quarter:].reshape(height // 2, width // 2)
    return y, cb, cr
