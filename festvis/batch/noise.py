"""Masking noise for perception stimuli and mixing it with speech at a set SNR.

The signal-to-noise ratio is defined over the whole clip, as stimulus builders
usually do: ``SNR = 10 log10(sum(s**2) / sum(n**2))`` with ``s`` the speech and
``n`` the added noise, both as written (after any common gain applied to avoid
clipping, which leaves the ratio unchanged). Three kinds of noise:

``white``
    Gaussian white noise.
``speech-shaped``
    Gaussian noise filtered to the long-term average spectrum of the item's own
    speech (Welch estimate, 32 ms Hann windows), so it masks the same frequency
    bands as the speech; its DC component is removed.
``file``
    A recording (e.g. babble or cafeteria noise), converted to mono, resampled to
    the speech's rate; a seeded random excerpt of the speech's length is taken,
    looping the file if it is shorter.

All noise is drawn from ``numpy.random.default_rng(seed)``, so the same seed gives
the same samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gcd

import numpy as np

from ..errors import InputError

#: Largest absolute sample value of a mixture; above it both parts are scaled down.
PEAK_LIMIT = 0.99


def white_noise(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` samples of unit-variance Gaussian white noise."""
    return rng.standard_normal(n)


def long_term_spectrum(speech: np.ndarray, rate: int) -> tuple[np.ndarray, np.ndarray]:
    """Long-term average power spectrum of ``speech`` (Welch, ~32 ms Hann windows).

    Welch's estimate as :func:`scipy.signal.welch` makes it with ``window="hann"``,
    ``detrend=False`` and half-overlapping segments (a test checks that the two agree
    to 1e-10), written here with NumPy's FFT: importing :mod:`scipy.signal` costs a
    batch worker about a second, more than the noise of a whole batch.

    Returns
    -------
    freqs : ndarray, shape (K,)
        Frequencies in Hz.
    psd : ndarray, shape (K,)
        Power spectral density (units of samples squared per Hz), one-sided.
    """
    x = np.asarray(speech, dtype=np.float64)
    nperseg = int(2 ** round(np.log2(max(rate * 0.032, 16))))
    nperseg = max(1, min(nperseg, len(x)))
    step = nperseg - nperseg // 2
    # the periodic Hann window (DFT-even), as scipy.signal.get_window("hann") gives it
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    if nperseg == 1:
        window = np.ones(1)
    segments = np.lib.stride_tricks.sliding_window_view(x, nperseg)[::step]
    spectra = np.fft.rfft(segments * window, axis=-1)
    power = np.mean(spectra.real ** 2 + spectra.imag ** 2, axis=0)
    power /= rate * float(np.sum(window * window))
    power[1:-1 if nperseg % 2 == 0 else None] *= 2.0  # one-sided: the negative frequencies
    return np.fft.rfftfreq(nperseg, d=1.0 / rate), power


def speech_shaped_noise(speech: np.ndarray, rate: int, n: int,
                        rng: np.random.Generator) -> np.ndarray:
    """``n`` samples of Gaussian noise with the long-term spectrum of ``speech``.

    White Gaussian noise is shaped in the frequency domain by the square root of
    :func:`long_term_spectrum` interpolated to the FFT bins (zero at DC).
    """
    freqs, psd = long_term_spectrum(speech, rate)
    if not np.any(psd > 0):
        raise InputError("the speech is silent; speech-shaped noise needs a spectrum")
    spectrum = np.fft.rfft(rng.standard_normal(n))
    bins = np.fft.rfftfreq(n, d=1.0 / rate)
    gain = np.sqrt(np.interp(bins, freqs, psd))
    gain[0] = 0.0
    return np.fft.irfft(spectrum * gain, n=n)


def resample(samples: np.ndarray, rate_in: int, rate_out: int) -> np.ndarray:
    """Resample by a rational factor (polyphase filter); identity if the rates match."""
    if rate_in == rate_out:
        return samples
    from scipy.signal import resample_poly

    g = gcd(rate_in, rate_out)
    return resample_poly(samples, rate_out // g, rate_in // g)


def excerpt(noise: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """A seeded random stretch of ``n`` samples of ``noise``, looping it if it is shorter."""
    if noise.size == 0:
        raise InputError("the noise file has no samples")
    if noise.size >= n:
        start = int(rng.integers(0, noise.size - n + 1))
        return noise[start:start + n].copy()
    start = int(rng.integers(0, noise.size))
    return np.take(noise, np.arange(start, start + n), mode="wrap")


@dataclass(frozen=True)
class Mixture:
    """Speech plus scaled noise, as it is written.

    Attributes
    ----------
    mix : ndarray, shape (N,)
        ``speech + noise`` (what the soundtrack holds).
    speech : ndarray, shape (N,)
        The speech part after the common gain.
    noise : ndarray, shape (N,)
        The noise part after scaling and the common gain.
    gain
        Common factor applied to both parts to keep the peak at or below
        :data:`PEAK_LIMIT` (1 when no clipping threatened).
    snr_db
        The SNR the parts were mixed at, in dB.
    """

    mix: np.ndarray
    speech: np.ndarray
    noise: np.ndarray
    gain: float
    snr_db: float


def mix_at_snr(speech: np.ndarray, noise: np.ndarray, snr_db: float) -> Mixture:
    """Scale ``noise`` so that speech/noise power is ``snr_db`` and add it to ``speech``.

    Parameters
    ----------
    speech, noise : ndarray, shape (N,)
        Samples in [-1, 1]; the same length.
    snr_db
        Wanted ratio of the speech's to the noise's mean power, in dB.

    Returns
    -------
    Mixture
        The mix and its parts; if the mix would exceed :data:`PEAK_LIMIT`, both parts
        are scaled by the same gain (the ratio is unchanged).

    Raises
    ------
    InputError
        If the speech or the noise is silent.
    """
    speech = np.asarray(speech, dtype=np.float64)
    noise = np.asarray(noise, dtype=np.float64)
    if speech.shape != noise.shape:
        raise ValueError(f"speech {speech.shape} and noise {noise.shape} differ in length")
    p_speech = float(np.mean(np.square(speech)))
    p_noise = float(np.mean(np.square(noise)))
    if p_speech <= 0:
        raise InputError("the speech is silent; an SNR is undefined")
    if p_noise <= 0:
        raise InputError("the noise is silent; it cannot be mixed at an SNR")
    scaled = noise * np.sqrt(p_speech / (p_noise * 10.0 ** (snr_db / 10.0)))
    mix = speech + scaled
    peak = float(np.max(np.abs(mix)))
    gain = min(1.0, PEAK_LIMIT / peak) if peak > 0 else 1.0
    return Mixture(mix=mix * gain, speech=speech * gain, noise=scaled * gain, gain=gain,
                   snr_db=float(snr_db))


def measure_snr(speech: np.ndarray, mixture: np.ndarray) -> float:
    """SNR in dB of ``mixture`` given its speech part: ``10 log10(sum s^2 / sum (m - s)^2)``."""
    speech = np.asarray(speech, dtype=np.float64)
    residual = np.asarray(mixture, dtype=np.float64) - speech
    p_noise = float(np.sum(np.square(residual)))
    if p_noise == 0:
        return float("inf")
    return 10.0 * float(np.log10(float(np.sum(np.square(speech))) / p_noise))


def make_noise(kind: str, speech: np.ndarray, rate: int, seed: int,
               noise_file: tuple[np.ndarray, int] | None = None) -> np.ndarray:
    """Noise of ``kind`` for ``speech`` (same length), drawn from ``default_rng(seed)``.

    Parameters
    ----------
    kind
        ``"white"``, ``"speech-shaped"`` or ``"file"``.
    speech : ndarray, shape (N,)
        The speech the noise is for (its length; its spectrum for speech-shaped).
    rate
        Sample rate of ``speech`` in Hz.
    seed
        Seed of the generator.
    noise_file
        ``(samples, rate)`` of the noise recording, for ``kind == "file"``.
    """
    rng = np.random.default_rng(seed)
    n = len(speech)
    if kind == "white":
        return white_noise(n, rng)
    if kind == "speech-shaped":
        return speech_shaped_noise(speech, rate, n, rng)
    if kind == "file":
        if noise_file is None:
            raise ValueError("noise kind 'file' needs noise_file")
        samples, noise_rate = noise_file
        return excerpt(resample(samples, noise_rate, rate), n, rng)
    raise ValueError(f"unknown noise kind {kind!r}")
