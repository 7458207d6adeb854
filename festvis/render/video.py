"""Writing frames out: MP4 with the audio muxed in, PNG frame sequences, GIF.

Everything goes through imageio and the ffmpeg that imageio-ffmpeg ships; no system
ffmpeg is needed.

Output kinds, chosen from the target path (:func:`output_kind`):

``video``
    ``.mp4``/``.m4v``/``.mov``/``.mkv``: H.264 (libx264), yuv420p, constant frame rate;
    with an audio track (AAC) when a sound file is given, silent otherwise.
    ``.webm``: VP9 (libvpx-vp9, constant quality ``-crf`` with ``-b:v 0``) and Opus, as
    browsers and ffmpeg users expect of WebM. The frame rate is written as the exact
    fraction (``30000/1001``, :func:`festvis.visemes.fps_fraction`).
``gif``
    ``.gif``: an animated GIF (Pillow, an adaptive palette per frame). GIF delays are
    whole centiseconds; the delays are rounded cumulatively so frame k still starts at
    k/fps to within 5 ms.
``png``
    a directory (an existing one, a path ending in ``/``, or a path without suffix):
    ``frame_00000.png``, ``frame_00001.png`` ... frame k shows time k/fps.

Length of the video against the audio (:func:`plan_timeline`): neither the segments
nor the recording is ever cut. The video lasts ``max(segment end, audio length)``,
rounded to whole frames (``n_frames = max(1, round(D * fps))``); if the audio is the
longer, the head holds its last pose to the end; if the segments are longer, the audio
is padded with silence. The muxed audio is then padded or trimmed (by less than half a
frame) to exactly ``n_frames / fps`` seconds, so the audio and video streams have the
same length. A difference between segment end and audio length of more than one frame
is reported as a warning (it usually means the wrong sound file).

Every output is atomic: frames are written to a temporary file (or directory) beside
the target and renamed into place only when the whole video has been written.
"""

from __future__ import annotations

import contextlib
import errno
import os
import queue
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, OutputError, ToolError, UsageError
from ..fileio import check_input_file, check_not_input, remove_temporary, temporary_beside
from ..fileio import commit as commit_file
from ..frames import check_fps, fps_fraction
from ..frames import n_frames as frame_count
from ..options import video_size_problem
from ..wav import read_pcm16, write_wav
from .yuv import PIXEL_FORMATS, frame_shape

VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv", ".webm")
#: Suffixes written as VP9 + Opus instead of H.264 + AAC.
VP9_SUFFIXES = (".webm",)
GIF_SUFFIXES = (".gif",)
KINDS = ("video", "gif", "png")
FRAME_PATTERN = "frame_{:05d}.png"


class TimelineWarning(UserWarning):
    """The audio and the segmentation differ in length by more than one frame."""


# ----------------------------------------------------------------------------------------
# Timeline: how many frames, how long


@dataclass(frozen=True)
class Timeline:
    """How long the output is, and why.

    Attributes
    ----------
    fps
        Frames per second.
    n_frames
        Number of frames; frame k shows time k / fps.
    segments_end
        End of the last segment in seconds.
    audio_duration
        Length of the sound file in seconds, or ``None`` without audio.
    """

    fps: float
    n_frames: int
    segments_end: float
    audio_duration: float | None = None

    @property
    def duration(self) -> float:
        """Length of the video in seconds: ``n_frames / fps``."""
        return self.n_frames / self.fps

    @property
    def mismatch(self) -> float:
        """Audio length minus segment end in seconds (0 without audio)."""
        return 0.0 if self.audio_duration is None else self.audio_duration - self.segments_end

    @property
    def times(self) -> np.ndarray:
        """Frame times in seconds, (n_frames,)."""
        return np.arange(self.n_frames) / self.fps

    def describe_mismatch(self) -> str | None:
        """A sentence about an audio/segment mismatch over one frame, else ``None``."""
        if self.audio_duration is None or abs(self.mismatch) <= 1.0 / self.fps:
            return None
        longer = "audio" if self.mismatch > 0 else "segmentation"
        fix = ("the head holds its last pose until the audio ends" if self.mismatch > 0
               else "the audio is padded with silence")
        return (f"audio lasts {self.audio_duration:.3f} s but the segments end at "
                f"{self.segments_end:.3f} s ({abs(self.mismatch) * 1000:.0f} ms, "
                f"{abs(self.mismatch) * self.fps:.1f} frames, longer {longer}); {fix}")


def cut_range(timeline: Timeline, start: float = 0.0, end: float | None = None
              ) -> tuple[int, int]:
    """The frames ``[k0, k1)`` of ``timeline`` that show times ``start`` .. ``end`` (s).

    As ffmpeg's ``-ss``/``-to`` on a constant-rate video: ``k0 = round(start * fps)``,
    ``k1 = round(end * fps)`` (``end`` ``None``: to the last frame), so the cut lasts
    ``(k1 - k0) / fps`` and its frame j shows time ``(k0 + j) / fps`` of the whole.

    Raises
    ------
    UsageError
        If the range is empty, starts before 0 or after the end of the video.
    """
    if not np.isfinite(start) or start < 0:
        raise UsageError(f"--start {start:g}: expected a time in seconds, 0 or more")
    if end is not None and (not np.isfinite(end) or end <= start):
        raise UsageError(f"--end {end:g}: must be after --start ({start:g} s)")
    k0 = round(start * timeline.fps)
    k1 = timeline.n_frames if end is None else min(round(end * timeline.fps),
                                                     timeline.n_frames)
    if k0 >= timeline.n_frames or k1 <= k0:
        raise UsageError(f"--start {start:g} s is not before the end of the video "
                         f"({timeline.duration:.3f} s)" if k0 >= timeline.n_frames else
                         f"--start {start:g} .. --end {end:g} holds no frame at "
                         f"{timeline.fps:g} fps")
    return k0, k1


def plan_timeline(segments_end: float, fps: float,
                  audio_duration: float | None = None) -> Timeline:
    """Decide the number of frames for segments ending at ``segments_end`` seconds.

    The video covers ``max(segments_end, audio_duration)``; ``n_frames =
    max(1, round(D * fps))``. See the module docstring for the rule and its reasons.
    """
    fps = check_fps(fps)
    duration = max(float(segments_end), audio_duration or 0.0)
    n_frames = frame_count(duration, fps)
    return Timeline(fps=fps, n_frames=n_frames, segments_end=float(segments_end),
                    audio_duration=audio_duration)


# ----------------------------------------------------------------------------------------
# Audio


def ffmpeg_exe() -> str:
    """Return the path of imageio-ffmpeg's bundled ffmpeg (ToolError if unavailable)."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception as exc:  # ImportError, RuntimeError when the binary is missing
        raise ToolError(f"ffmpeg from imageio-ffmpeg is not available ({exc})") from None


@dataclass(frozen=True)
class Audio:
    """Decoded audio.

    Attributes
    ----------
    samples
        (N, C) int16 samples (C channels).
    rate
        Sample rate in Hz.
    """

    samples: np.ndarray
    rate: int

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return len(self.samples) / self.rate


def read_audio(path: str | os.PathLike[str]) -> Audio:
    """Read a sound file as 16-bit PCM.

    WAV files are read directly (scipy; PCM of any width or IEEE float); anything else
    that ffmpeg reads (FLAC, MP3, OGG, the audio of a video) is decoded by ffmpeg.

    Raises
    ------
    InputError
        If the file is missing, empty or not audio.
    """
    path = check_input_file(path, "audio", "audio file")
    if path.suffix.lower() == ".wav":
        return Audio(*read_pcm16(path))
    return _decode_with_ffmpeg(path)


def _decode_with_ffmpeg(path: Path) -> Audio:
    exe = ffmpeg_exe()
    probe = subprocess.run([exe, "-hide_banner", "-i", str(path)], capture_output=True,
                           text=True, errors="replace")
    rate = channels = None
    for line in probe.stderr.splitlines():
        if "Audio:" in line and rate is None:
            for part in line.split(","):
                part = part.strip()
                if part.endswith(" Hz"):
                    rate = int(part.split()[0])
                elif part in ("mono", "stereo"):
                    channels = 1 if part == "mono" else 2
    if rate is None:
        raise InputError("not an audio file (ffmpeg finds no audio stream)", file=path)
    channels = channels or 1
    out = subprocess.run([exe, "-v", "error", "-i", str(path), "-vn", "-f", "s16le",
                          "-acodec", "pcm_s16le", "-ac", str(channels), "-"],
                         capture_output=True)
    if out.returncode != 0:
        msg = out.stderr.decode(errors="replace").strip().splitlines()
        raise InputError(f"cannot decode audio: {msg[-1] if msg else 'ffmpeg failed'}",
                         file=path)
    data = np.frombuffer(out.stdout, dtype="<i2").reshape(-1, channels)
    return Audio(data.copy(), rate)


def fit_audio(audio: Audio, duration: float) -> Audio:
    """Pad with silence or trim ``audio`` to ``duration`` seconds (rounded to samples)."""
    n = round(duration * audio.rate)
    samples = audio.samples
    if len(samples) >= n:
        samples = samples[:n]
    else:
        pad = np.zeros((n - len(samples), samples.shape[1]), dtype=samples.dtype)
        samples = np.concatenate([samples, pad])
    return Audio(np.ascontiguousarray(samples), audio.rate)


# ----------------------------------------------------------------------------------------
# Writers


def output_kind(target: str | os.PathLike[str]) -> str:
    """Return ``"video"``, ``"gif"`` or ``"png"`` for an output path (see module docstring).

    Raises
    ------
    UsageError
        For a file suffix festvis cannot write.
    """
    text = os.fspath(target)
    path = Path(text)
    if text.endswith(("/", os.sep)) or path.is_dir() or path.suffix == "":
        return "png"
    suffix = path.suffix.lower()
    if suffix in VIDEO_SUFFIXES:
        return "video"
    if suffix in GIF_SUFFIXES:
        return "gif"
    raise UsageError(f"cannot write {text!r}: give a video file ({', '.join(VIDEO_SUFFIXES)}), "
                     "a .gif, or a directory for PNG frames")


@dataclass(frozen=True)
class EncoderSettings:
    """H.264 encoder settings.

    Attributes
    ----------
    crf
        x264 constant rate factor, 0 (lossless) .. 51; 18 is visually lossless.
    preset
        x264 speed/size trade-off (``ultrafast`` .. ``veryslow``).
    audio_bitrate
        AAC bit rate, e.g. ``"128k"``.
    threads
        x264 encoder threads; ``None`` lets x264 choose from the number of cores. The
        encoded bytes depend on the thread count, so the default, 1, gives the same file
        on every machine. It also costs less: x264's frame threads pay only where the
        encoder is what a video waits for, and with the software rasterizer drawing on
        every core it never is (640x480, bundled head: 1.66 ms of CPU a frame on one
        thread, 1.9 ms on x264's three, for the same frames; issue 16).
    subme
        x264's sub-pixel motion refinement, 1 .. 11, or ``None`` for the preset's own.
        The default 1 (``veryfast``'s own is 2) takes 30 % less of x264's CPU time on
        the bundled head at 640x480 (1.7 against 2.4 ms a frame) for files 10 % larger at
        the same ``crf``, at the same fidelity (PSNR 52.1 against 52.0 dB; issue 16). The
        command line keeps it only with the default preset.
    aac_coder
        ffmpeg's AAC encoder's quantization search: ``"fast"`` (the default) or
        ``"twoloop"`` (ffmpeg's own default). On the 62 s espeak-ng utterance of
        ``scripts/bench_render.py`` (22.05 kHz mono, 128 kb/s), ``fast`` took 0.37 s of
        CPU against 0.97 s (0.4 ms less a video frame at 25 fps), for a file 1 % larger
        and a waveform closer to the input (SNR 38.1 against 32.7 dB; issue 16).
    """

    crf: int = 18
    preset: str = "veryfast"
    audio_bitrate: str = "128k"
    threads: int | None = 1
    subme: int | None = 1
    aac_coder: str = "fast"


class FrameWriter:
    """Write RGB frames to a video, GIF or PNG directory, atomically.

    Use as a context manager; the output appears at ``target`` only when the block ends
    without an exception::

        with FrameWriter("out.mp4", fps=25, size=(640, 480), audio="speech.wav",
                         n_frames=timeline.n_frames) as writer:
            for frame in frames:
                writer.append(frame)

    Parameters
    ----------
    target
        Output path; its kind follows :func:`output_kind` unless ``kind`` is given.
    fps
        Frames per second.
    size
        Frame (width, height) in pixels; every frame must have this size.
    audio
        Sound file (or decoded :class:`Audio`) to mux in (video only; ignored with a
        note for GIF and PNG output, which have no sound).
    n_frames
        The number of frames that will be written, when known: the audio is fitted to
        ``n_frames / fps`` up front. Without it the audio is fitted at :meth:`close`
        (it is then passed to ffmpeg only after the frames, via a second mux step).
    encoder
        H.264 settings.
    overlap
        Hand video frames to ffmpeg on a writer thread (the default), so that the
        caller renders the next frame meanwhile; ``False`` writes each frame in
        :meth:`append` (the pipeline before the thread, kept for the benchmark). The
        bytes written are the same either way.
    alpha
        RGBA frames (a transparent background): PNG frames or a .webm only.
    pixel_format
        What :meth:`append` takes: ``"rgb24"`` frames (the default), or ``"yuv420p"``
        frames ((H * 3 // 2, W), :mod:`festvis.render.yuv`) for a video, which ffmpeg
        encodes without converting them (the renderer converted them on the GPU).
    """

    def __init__(self, target: str | os.PathLike[str], *, fps: float, size: tuple[int, int],
                 audio: str | os.PathLike[str] | Audio | None = None,
                 n_frames: int | None = None, kind: str | None = None,
                 encoder: EncoderSettings | None = None, overlap: bool = True,
                 alpha: bool = False, pixel_format: str = "rgb24") -> None:
        self.target = Path(target)
        #: RGBA frames (a transparent background): PNG frames or VP9 with alpha only.
        self.alpha = bool(alpha)
        self.overlap = bool(overlap)
        self.kind = kind or output_kind(target)
        if self.kind not in KINDS:
            raise UsageError(f"unknown output kind {self.kind!r}; expected one of {KINDS}")
        self.fps = check_fps(fps)
        self.size = (int(size[0]), int(size[1]))
        if pixel_format not in PIXEL_FORMATS or (
                pixel_format == "yuv420p" and (self.kind != "video" or self.alpha)):
            raise ValueError(f"pixel format {pixel_format!r}: yuv420p frames go to a video "
                             "without alpha only; else rgb24")
        self.pixel_format = pixel_format
        self.encoder = encoder or EncoderSettings()
        if self.alpha and not (self.kind == "png" or self.target.suffix.lower() in VP9_SUFFIXES):
            raise UsageError(f"{self.target}: transparent frames go to PNG frames or a .webm")
        self.n_written = 0
        self.notes: list[str] = []
        self._audio: Audio | None = None
        if audio is not None:
            if self.kind == "video":
                self._audio = audio if isinstance(audio, Audio) else read_audio(audio)
            else:
                self.notes.append(f"{self.kind.upper()} output has no sound; audio not written")
        odd = video_size_problem(self.size) if self.kind == "video" else None
        if odd is not None:
            raise UsageError(odd)
        self._expected = n_frames
        check_not_input(self.target)
        self._tmpdir = temporary_beside(self.target, directory=True)
        self._writer = None
        self._feeder: _Feeder | None = None
        self._gif_frames: list[np.ndarray] = []
        self._closed = False
        try:
            self._open()
        except BaseException:
            remove_temporary(self._tmpdir)
            raise

    # -- opening ---------------------------------------------------------------------------

    def _open(self) -> None:
        if self.kind == "png":
            (self._tmpdir / "frames").mkdir()
            # PNG compression (zlib, which releases the GIL) overlaps rendering too
            self._feeder = _Feeder(self._write_png, threaded=self.overlap)
        elif self.kind == "video":
            audio_path = None
            if self._audio is not None and self._expected is not None:
                audio_path = self._prepare_audio(self._expected)
            self._writer = self._open_ffmpeg(self._tmpdir / f"video{self._suffix()}", audio_path)
            self._feeder = _Feeder(self._writer.append_data, threaded=self.overlap)

    def _suffix(self) -> str:
        return self.target.suffix.lower() or ".mp4"

    def _prepare_audio(self, n_frames: int) -> str:
        fitted = fit_audio(self._audio, n_frames / self.fps)
        path = self._tmpdir / "audio.wav"
        write_wav(path, fitted.samples, fitted.rate)
        return str(path)

    def _open_ffmpeg(self, path: Path, audio_path: str | None) -> _FfmpegPipe:
        import imageio_ffmpeg

        ffmpeg_exe()  # a clear ToolError if the binary is missing
        vp9 = path.suffix in VP9_SUFFIXES
        if vp9:
            # constant quality (crf with b:v 0); realtime/cpu-used 8 keeps VP9 near x264's
            # veryfast speed on a CPU; row-mt uses the cores
            output_params = ["-crf", str(self.encoder.crf), "-b:v", "0", "-deadline",
                             "realtime", "-cpu-used", "8", "-row-mt", "1",
                             "-map_metadata", "-1"]
        else:
            output_params = ["-crf", str(self.encoder.crf), "-preset", self.encoder.preset,
                             "-map_metadata", "-1"]
            if self.encoder.subme is not None:
                output_params += ["-x264-params", f"subme={int(self.encoder.subme)}"]
        if self.encoder.threads is not None:
            output_params += ["-threads", str(int(self.encoder.threads))]
        if path.suffix in (".mp4", ".m4v", ".mov"):
            output_params += ["-movflags", "+faststart"]
        if audio_path is not None:
            output_params += ["-b:a", self.encoder.audio_bitrate]
            if vp9:
                output_params += ["-ar", "48000"]  # Opus takes 8, 12, 16, 24 or 48 kHz
            else:
                output_params += ["-aac_coder", self.encoder.aac_coder]
        pix_fmt_in = "rgba" if self.alpha else self.pixel_format
        try:
            return _FfmpegPipe(imageio_ffmpeg.write_frames(
                str(path), self.size, pix_fmt_in=pix_fmt_in,
                pix_fmt_out="yuva420p" if self.alpha else "yuv420p",
                fps=fps_fraction(self.fps), codec="libvpx-vp9" if vp9 else "libx264",
                quality=None, macro_block_size=1, ffmpeg_log_level="error",
                output_params=output_params, audio_path=audio_path,
                audio_codec=("libopus" if vp9 else "aac") if audio_path else None))
        except Exception as exc:
            raise ToolError(f"cannot start ffmpeg: {exc}") from None

    # -- writing ---------------------------------------------------------------------------

    def append(self, frame: np.ndarray, *, copy: bool = True) -> None:
        """Add one (H, W, 3) uint8 RGB frame ((H, W, 4) RGBA for a writer with ``alpha``).

        A video frame is handed to ffmpeg by a writer thread while the caller goes on
        (renders the next frame): rendering and encoding overlap. The frame is kept until
        then, so it is copied first unless ``copy=False``, which a caller passes when the
        array is its own to give away (a fresh frame from a renderer, never modified).
        """
        if self._closed:
            raise RuntimeError("writer is closed")
        frame = np.asarray(frame)
        width, height = self.size
        shape = (height, width, 4) if self.alpha else frame_shape(self.size, self.pixel_format)
        if frame.shape != shape or frame.dtype != np.uint8:
            raise ValueError(f"frame must be {shape} uint8, got {frame.shape} {frame.dtype}")
        if self.kind == "video":
            try:
                self._feeder.put(np.array(frame) if copy else frame)
            except (OSError, BrokenPipeError) as exc:
                raise ToolError(f"ffmpeg failed while encoding {self.target}: {exc}") from None
        elif self.kind == "png":
            self._feeder.put((self.n_written, np.array(frame) if copy else frame))
        else:
            self._gif_frames.append(frame.copy())
        self.n_written += 1

    def _write_png(self, item: tuple[int, np.ndarray]) -> None:
        import imageio.v3 as iio

        index, frame = item
        try:
            iio.imwrite(self._tmpdir / "frames" / FRAME_PATTERN.format(index), frame)
        except OSError as exc:
            raise _write_error(exc, self.target) from None

    def close(self) -> Path:
        """Finish the output and move it into place; return the target path."""
        if self._closed:
            return self.target
        self._closed = True
        try:
            if self.n_written == 0:
                raise UsageError(f"no frames to write to {self.target}")
            if self.kind == "video":
                self._finish_video()
            elif self.kind == "gif":
                self._finish_gif()
            else:
                self._finish_png()
        finally:
            self._cleanup()
        return self.target

    def abort(self) -> None:
        """Stop without writing anything at ``target``."""
        if self._closed:
            return
        self._closed = True
        if self._feeder is not None:
            self._feeder.stop()
        if self._writer is not None:
            with contextlib.suppress(Exception):
                self._writer.close()
        self._cleanup()

    def _cleanup(self) -> None:
        if self._feeder is not None:  # no thread is left behind, whatever happened
            self._feeder.stop()
        remove_temporary(self._tmpdir)

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # -- finishing -------------------------------------------------------------------------

    def _finish_video(self) -> None:
        video = self._tmpdir / f"video{self._suffix()}"
        try:
            self._feeder.finish()
        except (OSError, BrokenPipeError) as exc:
            with contextlib.suppress(Exception):
                self._writer.close()
            raise ToolError(f"ffmpeg failed while encoding {self.target}: {exc}") from None
        try:
            self._writer.close()
        except Exception as exc:
            raise ToolError(f"ffmpeg failed while finishing {self.target}: {exc}") from None
        if self._audio is not None and self._expected is None:
            audio_path = self._prepare_audio(self.n_written)
            muxed = self._tmpdir / f"muxed{self._suffix()}"
            cmd = [ffmpeg_exe(), "-v", "error", "-y", "-i", str(video), "-i", audio_path,
                   "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy",
                   *(["-c:a", "libopus"] if self._suffix() in VP9_SUFFIXES else
                     ["-c:a", "aac", "-aac_coder", self.encoder.aac_coder]),
                   "-b:a", self.encoder.audio_bitrate, "-map_metadata", "-1", str(muxed)]
            result = subprocess.run(cmd, capture_output=True, text=True, errors="replace")
            if result.returncode != 0:
                raise ToolError(f"ffmpeg could not add the audio: {result.stderr.strip()}")
            video = muxed
        elif self._expected is not None and self._audio is not None \
                and self.n_written != self._expected:
            raise RuntimeError(f"wrote {self.n_written} frames, announced {self._expected}")
        commit_file(video, self.target)

    def _finish_gif(self) -> None:
        from PIL import Image

        # GIF delays are centiseconds; round the cumulative start times so that frame k
        # starts within 5 ms of k / fps
        starts = np.round(np.arange(len(self._gif_frames) + 1) * 100.0 / self.fps)
        delays = [int(d) * 10 for d in np.maximum(np.diff(starts), 1)]
        images = [Image.fromarray(f) for f in self._gif_frames]
        tmp = self._tmpdir / "out.gif"
        try:
            images[0].save(tmp, save_all=True, append_images=images[1:], duration=delays,
                           loop=0, optimize=False, disposal=1)
        except OSError as exc:
            raise _write_error(exc, self.target) from None
        self._gif_frames = []
        commit_file(tmp, self.target)

    def _finish_png(self) -> None:
        self._feeder.finish()  # every frame on disk (or the first write error raised)
        frames = self._tmpdir / "frames"
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(frames, 0o777 & ~mask)  # as a plain mkdir would have made it
        target = self.target
        if target.exists():
            if not target.is_dir():
                raise UsageError(f"{target} exists and is not a directory")
            foreign = [p.name for p in target.iterdir() if not _is_frame_name(p.name)]
            if foreign:
                raise UsageError(f"{target} holds files other than frame_*.png "
                                 f"({foreign[0]}, ...); refusing to replace it")
            old = self._tmpdir / "old"
            os.replace(target, old)
            os.replace(frames, target)
        else:
            commit_file(frames, target)


class _FfmpegPipe:
    """ffmpeg encoding the raw frames written to its standard input (imageio-ffmpeg's
    :func:`~imageio_ffmpeg.write_frames`, which starts it here, not at the first frame)."""

    def __init__(self, frames) -> None:
        self._frames = frames
        self._frames.send(None)  # starts ffmpeg

    def append_data(self, frame: np.ndarray) -> None:
        """Write one uint8 frame into the pipe (releases the GIL)."""
        self._frames.send(np.ascontiguousarray(frame))

    def close(self) -> None:
        """End the input and wait for ffmpeg to finish the file."""
        self._frames.close()


class _Feeder:
    """Hands frames to ``write`` (ffmpeg's pipe) on a thread of its own.

    The caller's thread renders frame k+1 while this one writes frame k into the pipe
    (the write releases the GIL), so the renderer and the encoder are busy at the same
    time. At most :attr:`depth` frames wait (bounded memory, about 1 MB each at
    640x480); the first frame goes out as soon as it is put (no start-up delay). An
    error of ``write`` is raised in the caller's thread at the next :meth:`put` or at
    :meth:`finish`; frames after it are dropped.
    """

    depth = 4
    _END = object()

    def __init__(self, write, *, threaded: bool = True) -> None:
        self._write = write
        self._queue: queue.Queue = queue.Queue(maxsize=self.depth)
        self._error: BaseException | None = None
        self._thread = None
        if threaded:
            self._thread = threading.Thread(target=self._run, name="festvis-encoder-feed",
                                            daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while True:
            frame = self._queue.get()
            if frame is self._END:
                return
            if self._error is None:
                try:
                    self._write(frame)
                except BaseException as exc:  # handed to the caller's thread
                    self._error = exc

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def put(self, frame: np.ndarray) -> None:
        """Queue one frame (blocks while :attr:`depth` frames wait)."""
        self._raise()
        if self._thread is None:
            self._write(frame)
        else:
            self._queue.put(frame)

    def finish(self) -> None:
        """Wait until every queued frame is written; raise the writer's error if any."""
        if self._thread is None:
            return
        self._queue.put(self._END)
        self._thread.join()
        self._raise()

    def stop(self) -> None:
        """Drop the frames not yet written and end the thread (after an error)."""
        if self._thread is None:
            return
        with contextlib.suppress(queue.Empty):
            while True:
                self._queue.get_nowait()
        self._error = self._error or RuntimeError("stopped")
        self._queue.put(self._END)
        self._thread.join()


def _write_error(exc: OSError, target: Path) -> OutputError:
    """An OS error while writing ``target`` (disk full, permissions) as one line."""
    why = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        why = "no space left on the device"
    return OutputError(f"cannot write: {why}", file=target)


def _is_frame_name(name: str) -> bool:
    return name.startswith("frame_") and name.endswith(".png") and name[6:-4].isdigit()


def write_frames(target: str | os.PathLike[str], frames, *, fps: float, size: tuple[int, int],
                 audio: str | os.PathLike[str] | Audio | None = None,
                 n_frames: int | None = None, encoder: EncoderSettings | None = None) -> Path:
    """Write an iterable of frames to ``target`` (any kind); return the path."""
    with FrameWriter(target, fps=fps, size=size, audio=audio, n_frames=n_frames,
                     encoder=encoder) as writer:
        for frame in frames:
            writer.append(frame)
    return writer.target
