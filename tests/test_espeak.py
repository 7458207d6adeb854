"""The built-in German front end: espeak-ng (from espeakng-loader) through ctypes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.io import wavfile

from festvis.errors import UsageError
from festvis.phonesets import canonicalize, load_phoneset
from festvis.tts.espeak import (
    PhonemeEvent,
    events_to_segments,
    synthesize,
    synthesize_events,
)

PAUSES = frozenset({"_", "_:", "_|"})


# ---- events -> segments (pure) ----------------------------------------------------------


def ev(name: str, t: float, pos: int = 1) -> PhonemeEvent:
    return PhonemeEvent(name, t, pos)


def test_segments_are_contiguous_and_cover_the_audio():
    events = [ev("g", 0.012), ev("'u:", 0.033), ev("t", 0.182), ev("_:", 0.30), ev("_", 0.40),
              ev("_|", 0.42), ev("v", 0.42), ev("i:", 0.50), ev("_", 0.60)]
    segs = events_to_segments(events, 0.70, pauses=PAUSES)
    assert [s.label for s in segs] == ["_", "g", "'u:", "t", "_", "v", "i:", "_"]
    assert segs[0].start == 0.0 and segs[-1].end == 0.70
    assert all(a.end == b.start for a, b in itertools.pairwise(segs))
    # the two pauses merged; the zero-length word marker "_|" dropped
    assert segs[4].start == 0.30 and segs[4].end == 0.42


def test_language_switch_prefixes_the_phones():
    events = [ev("d", 0.0), ev("a", 0.05), ev("(en)", 0.1), ev("k", 0.1), ev("'u:", 0.15),
              ev("l", 0.3), ev("(de)", 0.35), ev("_", 0.35)]
    segs = events_to_segments(events, 0.5, pauses=PAUSES)
    assert [s.label for s in segs] == ["d", "a", "en:k", "en:'u:", "en:l", "_"]


def test_no_events_is_one_pause():
    segs = events_to_segments([], 0.2, pauses=PAUSES)
    assert [(s.label, s.start, s.end) for s in segs] == [("_", 0.0, 0.2)]


# ---- the phone set ----------------------------------------------------------------------


GERMAN_NAMES = ["@", "3", "a", "A", "A:", "E", "E2", "E:", "e:", "I", "I:", "i:", "i2", "O",
                "o:", "U", "UR", "u:", "y", "y:", "Y:", "W", "aI", "aU", "OY", "iR", "EI", "oU",
                "A~", "O~", "W~", "p", "b", "t", "d", "k", "g", "?", "pF", "ts", "tS", "dZ",
                "f", "v", "s", "z", "S", "Z", "C", "x", "h", "g#", "m", "n", "N", "r", "R",
                "l", "l/", "l2", "j", "_!", "_", "_:", "_|"]


@pytest.mark.parametrize("stress", ["", "'", ",", "%", "'!", "="])
def test_every_german_phoneme_name_maps(stress):
    ps = load_phoneset("espeak_de")
    canonical = load_phoneset("sampa_de").features
    for name in GERMAN_NAMES:
        label = name if name.startswith("_") else stress + name
        phones = ps.lookup(label)
        assert phones, f"{label!r} unmapped"
        assert all(p in canonical for p in phones), (label, phones)


def test_espeak_specific_symbols():
    ps = load_phoneset("espeak_de")
    assert ps.lookup("'A:") == ("a:",)
    assert ps.lookup("3") == ("6",)          # vocalic r
    assert ps.lookup("W") == ("9",)          # short ö
    assert ps.lookup("Y:") == ("2:",)        # long ö
    assert ps.lookup("y") == ("Y",)          # short ü
    assert ps.lookup("pF") == ("pf",)
    assert ps.lookup("_!") == ("?",)         # glottalized vowel onset, not silence
    assert ps.lookup("_:") == ("_",)
    assert ps.lookup("en:'eI") == ("e:", "I")


# ---- the real library -------------------------------------------------------------------


@pytest.fixture(scope="module")
def guten_tag():
    return synthesize_events("Guten Tag, wie geht es Ihnen?")


def test_synthesis_gives_speech_and_phoneme_events(guten_tag):
    s = guten_tag
    assert s.rate == 22050
    assert 1.0 < s.duration < 4.0
    x = s.samples.astype(float) / 32768
    assert np.sqrt(np.mean(x**2)) > 0.02  # speech, not silence
    names = [p.name for p in s.phonemes]
    assert names[:5] == ["g", "'u:", "t", "@", "n"]
    times = [p.time for p in s.phonemes]
    assert times == sorted(times) and times[-1] <= s.duration + 1e-3
    assert [w.length for w in s.words][:2] == [5, 3]  # "Guten", "Tag"


def test_synthesis_is_deterministic(guten_tag):
    again = synthesize_events("Guten Tag, wie geht es Ihnen?")
    assert np.array_equal(again.samples, guten_tag.samples)
    assert again.phonemes == guten_tag.phonemes


def test_the_worker_runs_on_the_standard_library_alone(guten_tag):
    """The worker is started by path in isolated mode without site packages (a fast
    start): it imports nothing outside the standard library (not festvis, not NumPy,
    not espeakng_loader: the caller passes the library's paths) and gives the speech."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from festvis.tts import _espeak_lib

    library, data = _espeak_lib.loader_paths()
    request = {"text": "Guten Tag, wie geht es Ihnen?", "voice": "de", "rate": 175,
               "pitch": 50, "library": library, "data": data}
    script = str(Path(_espeak_lib.__file__).resolve())
    code = (f"import runpy, sys; sys.argv = [{script!r}]; "
            f"runpy.run_path({script!r}, run_name='__main__')")
    # the modules the worker imports, printed to stderr at its exit
    probe = ("import atexit, sys; atexit.register(lambda: sys.stderr.write("
             "' '.join(sorted(m.split('.')[0] for m in sys.modules))))\n")
    done = subprocess.run([sys.executable, "-I", "-S", "-c", probe + code],
                          input=json.dumps(request).encode(), capture_output=True,
                          timeout=120, check=True)
    header, _, audio = done.stdout.partition(b"\n")
    assert json.loads(header)["ok"]
    assert np.array_equal(np.frombuffer(audio, "<i2"), guten_tag.samples)
    modules = set(done.stderr.decode().split())
    assert "espeakng_loader" not in modules and "festvis" not in modules
    assert not modules & {"numpy", "site"}


def test_synthesize_returns_utterance_and_wav(tmp_path):
    wav = tmp_path / "gt.wav"
    utt, path = synthesize("Guten Tag, wie geht es Ihnen?", wav_out=wav)
    assert path == wav and utt.audio == wav and utt.phoneset == "espeak_de"
    rate, data = wavfile.read(wav)
    assert rate == 22050 and data.dtype == np.int16
    assert utt.end == pytest.approx(len(data) / rate)
    segs = utt.segments
    assert segs[0].start == 0.0
    assert all(a.end == pytest.approx(b.start) for a, b in itertools.pairwise(segs))
    canon = canonicalize(utt)
    phones = [s.phone for s in canon.segments]
    assert phones[:11] == ["_", "g", "u:", "t", "@", "n", "t", "a:", "k", "_", "v"]
    assert [w.text for w in utt.words] == ["Guten", "Tag", "wie", "geht", "es", "Ihnen"]
    assert utt.words[1].start == pytest.approx(segs[6].start)  # "Tag" starts at its /t/


@pytest.mark.parametrize("text", [
    "Zwölf Boxkämpfer jagen Viktor quer über den großen Sylter Deich.",
    "Das Restaurant hat Parfum und Bonbons. Ich habe Pfeffer, Quark und Chips.",
    "Fähre, Öl, Mühle, schön, müssen, Hütte, lustig, König, vier, nur, Uhr.",
    "Das Update für die Software ist cool, okay? Er sagte: 123 Euro!",
])
def test_real_german_maps_without_unknown_phones(text):
    utt, path = synthesize(text)
    try:
        canon = canonicalize(utt, unknown="error")
    finally:
        path.unlink()
    phones = {s.phone for s in canon.segments}
    assert phones <= set(load_phoneset("sampa_de").features)
    assert len(canon.segments) > 10


def test_glottal_onset_and_vocalic_r():
    utt, path = synthesize("Öl und Mauer")
    path.unlink()
    phones = [s.phone for s in canonicalize(utt).segments]
    assert "?" in phones and "6" in phones


def test_voice_variant_and_rate():
    slow = synthesize_events("Guten Tag", rate_wpm=100)
    fast = synthesize_events("Guten Tag", rate_wpm=300)
    assert slow.duration > 1.5 * fast.duration
    female = synthesize_events("Guten Tag", "de+f3")
    assert female.duration > 0.3


@pytest.mark.parametrize(("text", "voice", "message"), [
    ("", "de", "empty"), ("   ", "de", "empty"), ("Hallo", "xx-nonexistent", "no voice"),
])
def test_user_errors(text, voice, message):
    with pytest.raises(UsageError, match=message):
        synthesize_events(text, voice)


def test_out_of_range_settings():
    with pytest.raises(UsageError, match="rate"):
        synthesize_events("Hallo", rate_wpm=10)
    with pytest.raises(UsageError, match="pitch"):
        synthesize_events("Hallo", pitch=200)


# ---- the espeak-ng server --------------------------------------------------------------


def _one_shot(text: str, voice: str = "de", rate: int = 175, pitch: int = 50) -> bytes:
    """The reply of a one-shot worker process (a new interpreter) to a request."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from festvis.tts import _espeak_lib

    library, data = _espeak_lib.loader_paths()
    request = {"text": text, "voice": voice, "rate": rate, "pitch": pitch,
               "library": library, "data": data}
    done = subprocess.run([sys.executable, "-I", "-S",
                           str(Path(_espeak_lib.__file__).resolve())],
                          input=json.dumps(request).encode(), capture_output=True,
                          timeout=120, check=True)
    return done.stdout


def _samples(reply: bytes) -> np.ndarray:
    return np.frombuffer(reply.partition(b"\n")[2], "<i2")


SERVED = [("Der Lehrer kauft heute früh einen roten Ball am Montag.", "de", 175, 50),
          ("Mama baut eine Mauer", "de+f3", 175, 50),
          ("Vier Affen fahren Wagen", "de", 240, 70)]


def test_the_server_gives_a_new_processs_audio_every_time():
    """Each synthesis of the server (a child forked from it) equals a one-shot worker's,
    event for event and sample for sample, the same text said again included (espeak-ng
    in one process would differ the second time)."""
    from festvis.tts import _espeak_server

    _espeak_server.stop()
    for _ in range(2):
        for text, voice, rate, pitch in SERVED:
            got = synthesize_events(text, voice, rate_wpm=rate, pitch=pitch)
            ref = _one_shot(text, voice, rate, pitch)
            assert np.array_equal(got.samples, _samples(ref)), (text, voice)
            header = __import__("json").loads(ref.partition(b"\n")[0])
            assert [[p.name, round(p.time * 1000), p.text_position] for p in got.phonemes] \
                == header["phonemes"]
    assert _espeak_server._SERVER.proc is not None  # it was the server that answered


def test_a_dead_server_is_replaced():
    import os
    import signal

    from festvis.tts import _espeak_server

    first = synthesize_events("Guten Tag")
    proc = _espeak_server._SERVER.proc
    assert proc is not None
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    again = synthesize_events("Guten Tag")  # answered by a new server (or a one-shot)
    assert np.array_equal(again.samples, first.samples)
    assert _espeak_server._SERVER.proc is not proc


def test_the_server_answers_a_bad_request_with_an_error():
    import json

    from festvis.tts import _espeak_server

    answer = _espeak_server.ask(b"[1, 2]", 60.0)
    assert answer is not None and json.loads(answer)["ok"] is False
    answer = _espeak_server.ask(json.dumps({"voice": "de"}).encode(), 60.0)  # no text
    assert json.loads(answer)["ok"] is False and "worker failed" in json.loads(answer)["message"]
    assert len(synthesize_events("Ja").samples) > 0  # and it goes on serving


def test_a_forked_process_starts_its_own_server():
    """A process forked after the server started does not write into its parent's pipes."""
    import multiprocessing

    from festvis.tts import _espeak_server

    ref = synthesize_events("Guten Abend")
    parent_server = _espeak_server._SERVER.proc
    with multiprocessing.get_context("fork").Pool(1) as pool:
        child = pool.apply(_samples_in_child, ("Guten Abend",))
    assert np.array_equal(child, ref.samples)
    assert _espeak_server._SERVER.proc is parent_server
    assert np.array_equal(synthesize_events("Guten Abend").samples, ref.samples)


def _samples_in_child(text: str) -> np.ndarray:
    from festvis.tts import _espeak_server

    server = _espeak_server._SERVER
    inherited = server.proc
    out = synthesize_events(text).samples
    assert server.proc is not inherited and server.owner == __import__("os").getpid()
    return out


def test_a_voice_variant_sounds_the_same_in_another_second():
    """espeak-ng seeds the noise of its voice variants (de+f3: breath) with the clock at
    initialization; festvis fixes the seed, so the same text gives the same samples
    whenever it is said (before, two one-shot workers 1.2 s apart differed from the first
    sample on)."""
    import time

    first = _samples(_one_shot("Mama baut eine Mauer", "de+f3", 175, 50))
    time.sleep(1.1)
    again = _samples(_one_shot("Mama baut eine Mauer", "de+f3", 175, 50))
    assert len(first) > 10_000 and np.array_equal(first, again)
