"""WAV files: the one place festvis reads and writes them.

Samples come in two shapes, each for one kind of caller:

- 16-bit PCM, ``(N, C)`` int16 (:func:`read_pcm16`): what the video writer muxes;
- mono float64 in ``[-1, 1]``, ``(N,)`` (:func:`read_mono`): what the stimulus tools
  (noise mixing, levels) compute with.

Every writer is atomic (a temporary file renamed into place) and writes 16-bit PCM with a
plain RIFF header and no metadata, so the same samples always give the same bytes. Rates
are in Hz, durations in seconds.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "tone.wav"
>>> tone = 0.5 * np.sin(2 * np.pi * 440 * np.arange(1600) / 16000)
>>> _ = write_wav(path, tone, 16000)
>>> samples, rate = read_mono(path)
>>> rate, len(samples), round(wave_seconds(path), 3)
(16000, 1600, 0.1)
"""

from __future__ import annotations

import os
import warnings
import wave
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import InputError
from .fileio import atomic_path, check_input_file


def read_wav(path: str | os.PathLike[str]) -> tuple[np.ndarray, int]:
    """Read a WAV file as stored: PCM of any width (8, 16, 24, 32 bit) or IEEE float.

    Returns
    -------
    data : ndarray, shape (N,) or (N, C)
        The samples in the file's own type (24-bit left-justified in int32, as scipy reads).
    rate : int
        Sample rate in Hz.

    Raises
    ------
    InputError
        If the file is missing or not a WAV file scipy can read.
    """
    from scipy.io import wavfile

    path = check_input_file(path, "audio", "audio file")  # a regular file, within the limit
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", wavfile.WavFileWarning)
            rate, data = wavfile.read(path)
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(f"not a readable WAV file: {exc}", file=path) from None
    return np.asarray(data), int(rate)


def to_int16(data: np.ndarray) -> np.ndarray:
    """Samples of any WAV type as ``(N, C)`` int16 (float full scale 1.0 is 32767)."""
    if data.ndim == 1:
        data = data[:, None]
    if data.dtype == np.int16:
        return np.ascontiguousarray(data)
    if data.dtype.kind == "f":
        return (np.clip(data, -1.0, 1.0) * 32767.0).round().astype(np.int16)
    if data.dtype == np.uint8:
        return ((data.astype(np.int16) - 128) * 256).astype(np.int16)
    if data.dtype.kind == "i":  # int32 (also 24-bit WAV, which scipy left-justifies)
        shift = 8 * data.dtype.itemsize - 16
        return (data >> shift).astype(np.int16)
    raise ValueError(f"unsupported sample type {data.dtype}")


def to_mono_float(data: np.ndarray) -> np.ndarray:
    """Samples of any WAV type as mono float64 in ``[-1, 1]`` (channels averaged)."""
    if data.dtype == np.uint8:
        samples = (data.astype(np.float64) - 128.0) / 128.0
    elif np.issubdtype(data.dtype, np.integer):
        samples = data.astype(np.float64) / float(-np.iinfo(data.dtype).min)
    else:
        samples = data.astype(np.float64)
    if samples.ndim == 2:
        samples = samples.mean(axis=1)
    return samples


def to_pcm16(samples: np.ndarray) -> np.ndarray:
    """Quantize float samples in [-1, 1] to int16 (round to nearest, clip at full scale)."""
    return np.clip(np.rint(np.asarray(samples, dtype=np.float64) * 32768.0),
                   -32768, 32767).astype(np.int16)


def read_pcm16(path: str | os.PathLike[str]) -> tuple[np.ndarray, int]:
    """Read a WAV file as ``(N, C)`` int16 samples and the rate in Hz (InputError if bad)."""
    data, rate = read_wav(path)
    return to_int16(data), rate


def read_mono(path: str | os.PathLike[str]) -> tuple[np.ndarray, int]:
    """Read a WAV file as mono float64 samples in [-1, 1] and the rate in Hz.

    Raises
    ------
    InputError
        If the file is missing, not a readable WAV file, or has no samples.
    """
    data, rate = read_wav(path)
    samples = to_mono_float(data)
    if samples.size == 0:
        raise InputError("the WAV file has no samples", file=path)
    return samples, rate


def write_wav(path: str | os.PathLike[str], samples: np.ndarray, rate: int) -> Path:
    """Write samples as 16-bit PCM WAV, atomically; return the path.

    Parameters
    ----------
    path
        Target file.
    samples : ndarray, shape (N,) or (N, C)
        Float samples in [-1, 1] (quantized by :func:`to_pcm16`, values beyond clipped),
        or integer samples taken as 16-bit PCM. One channel may be given as ``(N, 1)``.
    rate
        Sample rate in Hz.
    """
    from scipy.io import wavfile

    data = np.asarray(samples)
    data = to_pcm16(data) if data.dtype.kind == "f" else data.astype(np.int16, copy=False)
    if data.ndim == 2 and data.shape[1] == 1:
        data = data[:, 0]
    path = Path(path)
    with atomic_path(path) as tmp:
        wavfile.write(tmp, int(rate), data)
    return path


def _open_wave(path: str | os.PathLike[str]) -> wave.Wave_read:
    try:
        return wave.open(os.fspath(path), "rb")
    except (wave.Error, EOFError, OSError) as exc:
        raise InputError(f"not a readable PCM wave file: {exc}", file=path) from None


def wave_seconds(path: str | os.PathLike[str]) -> float:
    """Return the duration of a PCM wave file in seconds (InputError if it is not one)."""
    try:
        with _open_wave(path) as w:
            return w.getnframes() / float(w.getframerate())
    except (wave.Error, EOFError, OSError) as exc:
        raise InputError(f"not a readable PCM wave file: {exc}", file=path) from None


def join_waves(waves: Sequence[Path], slots: Sequence[float], out: Path) -> Path:
    """Concatenate PCM waves as stored, each padded with silence to its slot length (s).

    The sample bytes are copied, whatever their width, so nothing is re-quantized.

    Raises
    ------
    InputError
        If a wave cannot be read or the waves differ in rate, width or channels.
    """
    params = None
    with atomic_path(out) as tmp, wave.open(os.fspath(tmp), "wb") as dst:
        for path, slot in zip(waves, slots, strict=True):
            with _open_wave(path) as src:
                p = (src.getnchannels(), src.getsampwidth(), src.getframerate())
                if params is None:
                    params = p
                    dst.setnchannels(p[0])
                    dst.setsampwidth(p[1])
                    dst.setframerate(p[2])
                elif p != params:
                    raise InputError(f"wave format {p} differs from the first part's {params} "
                                     "(channels, bytes per sample, rate)", file=path)
                n = src.getnframes()
                dst.writeframes(src.readframes(n))
                pad = round(slot * p[2]) - n
                if pad > 0:
                    dst.writeframes(b"\x00" * (pad * p[0] * p[1]))
    return out
