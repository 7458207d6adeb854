"""Reading a written video back: streams, codecs, frame count, durations, audio samples.

imageio-ffmpeg ships ffmpeg but not ffprobe, so this module asks ffmpeg itself: the
stream list that ``ffmpeg -i`` prints, and a decode of each stream to count frames
and audio samples exactly (container durations are rounded and include codec
padding). Used by the tests and by anyone who wants to verify a stimulus.
"""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .video import ffmpeg_exe

_STREAM = re.compile(
    r"Stream #\d+:(\d+)(?:\[\w+\])?(?:\(\w+\))?: (Video|Audio|Subtitle|Data): (.*)")
_DURATION = re.compile(r"Duration: (\d+):(\d+):(\d+\.\d+)")


@dataclass(frozen=True)
class StreamInfo:
    """One stream as ``ffmpeg -i`` describes it."""

    index: int
    kind: str  # "video", "audio", ...
    codec: str
    description: str


@dataclass(frozen=True)
class VideoInfo:
    """What a video file holds.

    Attributes
    ----------
    streams
        All streams in file order.
    duration
        Container duration in seconds (10 ms resolution, as ffmpeg prints it).
    width, height
        Frame size in pixels of the first video stream.
    pix_fmt
        Pixel format of the first video stream (``"yuv420p"``).
    fps
        Frame rate of the first video stream.
    n_frames
        Frames decoded from the first video stream.
    audio_rate
        Sample rate in Hz of the first audio stream (``None`` without audio).
    audio_samples
        Decoded samples of the first audio stream, after the container's edit list
        (so AAC priming is not counted).
    """

    streams: list[StreamInfo] = field(default_factory=list)
    duration: float | None = None
    width: int | None = None
    height: int | None = None
    pix_fmt: str | None = None
    fps: float | None = None
    n_frames: int | None = None
    audio_rate: int | None = None
    audio_samples: int | None = None

    def codecs(self, kind: str) -> list[str]:
        """The codecs of the streams of ``kind`` (``"video"``/``"audio"``)."""
        return [s.codec for s in self.streams if s.kind == kind]

    @property
    def video_duration(self) -> float | None:
        """Frames over frame rate, in seconds."""
        if self.n_frames is None or not self.fps:
            return None
        return self.n_frames / self.fps

    @property
    def audio_duration(self) -> float | None:
        """Decoded audio samples over the sample rate, in seconds."""
        if self.audio_samples is None or not self.audio_rate:
            return None
        return self.audio_samples / self.audio_rate


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([ffmpeg_exe(), "-hide_banner", *args], capture_output=True)


def probe(path: str | os.PathLike[str]) -> VideoInfo:
    """Describe the video file at ``path`` (see :class:`VideoInfo`).

    Raises
    ------
    InputError
        If the file does not exist or ffmpeg cannot read it.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("no such video file", file=path)
    text = _run(["-i", str(path)]).stderr.decode(errors="replace")
    if "Invalid data found" in text or "Stream #" not in text:
        raise InputError("not a video file ffmpeg can read", file=path)
    streams = []
    width = height = fps = pix_fmt = rate = None
    for line in text.splitlines():
        m = _STREAM.search(line)
        if not m:
            continue
        index, kind, desc = int(m.group(1)), m.group(2).lower(), m.group(3)
        codec = desc.split(",")[0].split()[0]
        streams.append(StreamInfo(index, kind, codec, desc))
        if kind == "video" and width is None:
            size = re.search(r"\b(\d{2,5})x(\d{2,5})\b", desc)
            if size:
                width, height = int(size.group(1)), int(size.group(2))
            fmt = re.search(r"\b(yuv\w+|rgb\w+|bgr\w+|pal8|gray\w*|nv12)\b", desc)
            pix_fmt = fmt.group(1) if fmt else None
            f = re.search(r"([\d.]+) fps", desc)
            fps = float(f.group(1)) if f else None
        if kind == "audio" and rate is None:
            r = re.search(r"(\d+) Hz", desc)
            rate = int(r.group(1)) if r else None
    d = _DURATION.search(text)
    duration = None
    if d:
        duration = int(d.group(1)) * 3600 + int(d.group(2)) * 60 + float(d.group(3))
    n_frames = None
    if any(s.kind == "video" for s in streams):
        out = _run(["-i", str(path), "-map", "0:v:0", "-f", "framemd5", "-"])
        n_frames = sum(1 for line in out.stdout.decode(errors="replace").splitlines()
                       if line and not line.startswith("#"))
    samples = None
    if rate is not None:
        samples = len(read_audio_track(path)) if rate else None
    return VideoInfo(streams=streams, duration=duration, width=width, height=height,
                     pix_fmt=pix_fmt, fps=fps, n_frames=n_frames, audio_rate=rate,
                     audio_samples=samples)


def read_audio_track(path: str | os.PathLike[str]) -> np.ndarray:
    """Decode the first audio stream of ``path`` to mono float samples in -1..1."""
    out = _run(["-v", "error", "-i", str(path), "-map", "0:a:0", "-ac", "1", "-f", "f32le",
                "-acodec", "pcm_f32le", "-"])
    if out.returncode != 0:
        raise InputError("cannot decode the audio stream", file=path)
    return np.frombuffer(out.stdout, dtype="<f4").copy()


def read_frames(path: str | os.PathLike[str]) -> np.ndarray:
    """Decode every video frame of ``path`` to an (N, H, W, 3) uint8 RGB array."""
    import imageio.v3 as iio

    return np.asarray(iio.imread(path, plugin="FFMPEG" if Path(path).suffix != ".gif"
                                 else None, index=None))
