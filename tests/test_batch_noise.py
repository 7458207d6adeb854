"""Noise for stimuli: white, speech-shaped, from a file; mixing at an SNR, measured back."""

from __future__ import annotations

import numpy as np
import pytest

from festvis.batch.noise import (
    PEAK_LIMIT,
    excerpt,
    long_term_spectrum,
    make_noise,
    measure_snr,
    mix_at_snr,
    resample,
)
from festvis.errors import InputError
from festvis.wav import read_mono as read_wav
from festvis.wav import write_wav

RATE = 16000


def _speech_like(seconds: float = 1.0, seed: int = 0) -> np.ndarray:
    """A voiced, low-pass signal with pauses: harmonics of 120 Hz falling 12 dB/octave."""
    t = np.arange(int(seconds * RATE)) / RATE
    f0 = 120.0
    x = sum((1.0 / k**2) * np.sin(2 * np.pi * f0 * k * t + k) for k in range(1, 40))
    envelope = (np.sin(2 * np.pi * 3 * t) > -0.3).astype(float)
    rng = np.random.default_rng(seed)
    return 0.3 * x * envelope / np.max(np.abs(x)) + 1e-4 * rng.standard_normal(t.size)


@pytest.mark.parametrize("kind", ["white", "speech-shaped"])
@pytest.mark.parametrize("snr", [-10.0, 0.0, 7.5, 30.0])
def test_written_file_has_the_snr(tmp_path, kind, snr):
    speech = _speech_like()
    noise = make_noise(kind, speech, RATE, seed=3)
    mixture = mix_at_snr(speech, noise, snr)
    path = write_wav(tmp_path / "mix.wav", mixture.mix, RATE)
    written, rate = read_wav(path)
    assert rate == RATE and written.shape == speech.shape
    # measured independently: the written file minus the (scaled) clean speech
    residual = written - mixture.gain * speech
    measured = 10 * np.log10(np.sum((mixture.gain * speech) ** 2) / np.sum(residual**2))
    assert abs(measured - snr) < 0.1
    assert abs(measure_snr(mixture.speech, written) - snr) < 0.1


def test_loud_mixture_is_scaled_not_clipped(tmp_path):
    speech = 0.95 * _speech_like() / np.max(np.abs(_speech_like()))
    mixture = mix_at_snr(speech, make_noise("white", speech, RATE, seed=1), -6.0)
    assert mixture.gain < 1.0
    assert np.max(np.abs(mixture.mix)) <= PEAK_LIMIT + 1e-12
    written, _ = read_wav(write_wav(tmp_path / "x.wav", mixture.mix, RATE))
    assert abs(measure_snr(mixture.speech, written) - (-6.0)) < 0.1
    np.testing.assert_allclose(mixture.speech, speech * mixture.gain)


def test_speech_shaped_noise_follows_the_speech_spectrum():
    speech = _speech_like(2.0)
    shaped = make_noise("speech-shaped", speech, RATE, seed=5)
    white = make_noise("white", speech, RATE, seed=5)
    freqs, p_speech = long_term_spectrum(speech, RATE)
    _, p_shaped = long_term_spectrum(shaped, RATE)
    _, p_white = long_term_spectrum(white, RATE)
    band = (freqs > 100) & (freqs < 4000)
    log_s, log_n, log_w = (10 * np.log10(p[band]) for p in (p_speech, p_shaped, p_white))
    # the shaped noise's long-term spectrum tracks the speech's (smoothed), white noise's does not
    smooth = np.convolve(log_s, np.ones(5) / 5, mode="same")
    assert np.corrcoef(smooth, log_n)[0, 1] > 0.9
    assert abs(np.corrcoef(smooth, log_w)[0, 1]) < 0.3
    low, high = freqs[band] < 500, freqs[band] > 2000
    assert log_n[low].mean() - log_n[high].mean() > 20  # speech-like tilt
    assert abs(log_w[low].mean() - log_w[high].mean()) < 2  # flat
    assert abs(shaped.mean()) < 1e-3 * shaped.std()


@pytest.mark.parametrize("n, rate", [(66150, 22050), (32000, 16000), (700, 22050),
                                     (300, 8000), (5, 16000), (1, 16000)])
def test_long_term_spectrum_is_scipys_welch(n, rate):
    """The NumPy Welch estimate equals scipy.signal.welch (Hann, no detrend, half overlap)
    to 1e-10 of the peak: the speech-shaped noise changed only in rounding when scipy.signal
    went out of the batch (measured: under 2e-15)."""
    from scipy.signal import welch

    x = _speech_like(n / RATE + 1.0)[:n]
    nperseg = min(int(2 ** round(np.log2(max(rate * 0.032, 16)))), n)
    f_ref, p_ref = welch(x, fs=rate, window="hann", nperseg=nperseg, detrend=False)
    freqs, psd = long_term_spectrum(x, rate)
    np.testing.assert_array_equal(freqs, f_ref)
    np.testing.assert_allclose(psd, p_ref, rtol=0, atol=1e-10 * max(p_ref.max(), 1e-300))


def test_speech_shaped_noise_does_not_import_scipy_signal():
    """A batch worker making speech-shaped noise never pays for importing scipy.signal."""
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from festvis.batch.noise import make_noise\n"
            "speech = np.sin(np.arange(22050) / 7.0)\n"
            "make_noise('speech-shaped', speech, 22050, seed=1)\n"
            "print('scipy.signal' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=120)
    assert done.stdout.strip() == "False"


def test_noise_is_seeded():
    speech = _speech_like()
    for kind in ("white", "speech-shaped"):
        a = make_noise(kind, speech, RATE, seed=11)
        np.testing.assert_array_equal(a, make_noise(kind, speech, RATE, seed=11))
        assert not np.array_equal(a, make_noise(kind, speech, RATE, seed=12))


def test_file_noise_excerpt_loops_and_resamples():
    rng = np.random.default_rng(0)
    babble = rng.standard_normal(8000)  # 0.5 s at 16 kHz
    speech = _speech_like(1.0)
    long = make_noise("file", speech, RATE, seed=1, noise_file=(babble, RATE))
    assert long.shape == speech.shape
    # shorter than the speech: the file is looped from a seeded start
    start = int(np.flatnonzero(np.isclose(babble, long[0]))[0])
    np.testing.assert_array_equal(long, np.take(babble, np.arange(start, start + 16000),
                                                mode="wrap"))
    # longer: a contiguous excerpt
    piece = excerpt(babble, 1000, np.random.default_rng(2))
    k = int(np.flatnonzero(np.isclose(babble, piece[0]))[0])
    np.testing.assert_array_equal(piece, babble[k:k + 1000])
    # another rate is resampled to the speech's rate
    assert resample(babble, 8000, 16000).shape == (16000,)
    at_8k = make_noise("file", speech, RATE, seed=1, noise_file=(babble[:4000], 8000))
    assert at_8k.shape == speech.shape


def test_silence_cannot_be_mixed():
    with pytest.raises(InputError, match="silent"):
        mix_at_snr(np.zeros(100), np.ones(100), 0.0)
    with pytest.raises(InputError, match="silent"):
        mix_at_snr(np.ones(100), np.zeros(100), 0.0)


def test_wav_round_trip_is_byte_stable(tmp_path):
    x = _speech_like(0.2)
    a = write_wav(tmp_path / "a.wav", x, RATE).read_bytes()
    b = write_wav(tmp_path / "b.wav", x, RATE).read_bytes()
    assert a == b and a[:4] == b"RIFF" and len(a) == 44 + 2 * len(x)
    back, _ = read_wav(tmp_path / "a.wav")
    assert np.max(np.abs(back - x)) <= 0.5 / 32768 + 1e-12


def test_unreadable_wav(tmp_path):
    (tmp_path / "bad.wav").write_bytes(b"not a wav")
    with pytest.raises(InputError, match="WAV"):
        read_wav(tmp_path / "bad.wav")
