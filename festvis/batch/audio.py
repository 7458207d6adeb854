"""WAV input and output for stimuli: mono float samples in [-1, 1] at a sample rate in Hz.

Writing is 16-bit PCM with a plain RIFF header and no metadata, so the same samples
always give the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileio import atomic_path, check_input_file


def read_wav(path: str | Path) -> tuple[np.ndarray, int]:
    """Read a WAV file as mono float64 samples.

    Parameters
    ----------
    path
        A PCM (8, 16, 24, 32-bit) or float WAV file.

    Returns
    -------
    samples : ndarray, shape (N,)
        The samples in [-1, 1]; channels are averaged.
    rate : int
        Sample rate in Hz.

    Raises
    ------
    InputError
        If the file is missing or not a WAV file scipy can read.
    """
    from scipy.io import wavfile

    path = check_input_file(path, "audio")  # a regular file; an input of the running item
    try:
        rate, data = wavfile.read(path)
    except FileNotFoundError:
        raise InputError("no such file", file=path) from None
    except (ValueError, EOFError) as exc:
        raise InputError(f"not a readable WAV file: {exc}", file=path) from None
    if data.dtype == np.uint8:
        samples = (data.astype(np.float64) - 128.0) / 128.0
    elif np.issubdtype(data.dtype, np.integer):
        samples = data.astype(np.float64) / float(-np.iinfo(data.dtype).min)
    else:
        samples = data.astype(np.float64)
    if samples.ndim == 2:
        samples = samples.mean(axis=1)
    if samples.size == 0:
        raise InputError("the WAV file has no samples", file=path)
    return samples, int(rate)


def to_pcm16(samples: np.ndarray) -> np.ndarray:
    """Quantize float samples in [-1, 1] to int16 (round to nearest, clip at full scale)."""
    return np.clip(np.rint(np.asarray(samples, dtype=np.float64) * 32768.0),
                   -32768, 32767).astype(np.int16)


def write_wav(path: str | Path, samples: np.ndarray, rate: int) -> Path:
    """Write mono samples as 16-bit PCM WAV, atomically.

    Parameters
    ----------
    path
        Target file.
    samples : ndarray, shape (N,)
        Samples in [-1, 1] (values beyond are clipped).
    rate
        Sample rate in Hz.
    """
    from scipy.io import wavfile

    path = Path(path)
    with atomic_path(path) as tmp:
        wavfile.write(tmp, int(rate), to_pcm16(samples))
    return path


def rms_dbfs(samples: np.ndarray) -> float:
    """Root-mean-square level in dB relative to full scale (a full-scale square wave is 0)."""
    power = float(np.mean(np.square(samples)))
    return 10.0 * np.log10(power) if power > 0 else float("-inf")
