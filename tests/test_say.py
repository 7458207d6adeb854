"""``festvis say``: German text to a talking-head video with its voice, read back.

The README's main job. The video is read back with the bundled ffmpeg: its audio must
be the spoken sentence (the espeak-ng speech, not silence, of the same length) and its
length must match the speech within one frame; for "Mama baut eine Mauer" the mouth
must visibly open on the vowels and close on the bilabials.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import wavfile

from festvis.cli import main
from festvis.render.probe import probe, read_audio_track, read_frames

FPS = 25


def envelope(x: np.ndarray, rate: int, win_s: float = 0.02) -> np.ndarray:
    """RMS in consecutive windows of ``win_s`` seconds."""
    n = int(rate * win_s)
    x = x[: len(x) // n * n].reshape(-1, n)
    return np.sqrt((x.astype(float) ** 2).mean(axis=1))


@pytest.fixture(scope="module")
def guten_tag(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("say")
    out, wav = tmp / "guten_tag.mp4", tmp / "speech.wav"
    status = main(["-q", "say", "Guten Tag, wie geht es Ihnen?", "-o", str(out),
                   "--size", "160x120", "--wav", str(wav)])
    assert status == 0
    return out, wav


def test_say_video_streams_and_length(guten_tag):
    out, wav = guten_tag
    rate, speech = wavfile.read(wav)
    duration = len(speech) / rate
    assert 1.0 < duration < 4.0
    info = probe(out)
    assert [s.kind for s in info.streams] == ["video", "audio"]
    assert info.codecs("video") == ["h264"] and info.codecs("audio") == ["aac"]
    assert info.pix_fmt == "yuv420p" and (info.width, info.height) == (160, 120)
    assert info.n_frames == max(1, round(duration * FPS))
    assert abs(info.video_duration - duration) <= 1 / FPS
    assert abs(info.audio_duration - duration) <= 1 / FPS


def test_say_audio_is_the_spoken_sentence(guten_tag):
    out, wav = guten_tag
    rate, speech = wavfile.read(wav)
    track = read_audio_track(out)
    info = probe(out)
    assert info.audio_rate == rate
    speech = speech.astype(float) / 32768
    n = min(len(track), len(speech))
    # speech, not silence
    assert np.sqrt(np.mean(track[:n] ** 2)) > 0.02
    # and the same speech: the loudness contours agree
    a, b = envelope(track[:n], rate), envelope(speech[:n], rate)
    assert np.corrcoef(a, b)[0, 1] > 0.95


def test_say_frames_show_a_face_on_the_background(guten_tag):
    out, _ = guten_tag
    frames = read_frames(out)
    first = frames[0].astype(int)
    # the default background, #6b737a (a grey), within the encoder's rounding
    grey = np.all(np.abs(first - (107, 115, 122)) <= 6, axis=2)
    assert grey[:5, :5].all() and grey[:5, -5:].all()  # background in the top corners
    assert not grey[50:70, 70:90].any()                # the face in the middle
    assert 0.2 < grey.mean() < 0.9
    # the face moves while it speaks
    diffs = [np.abs(frames[k].astype(int) - frames[0]).max() for k in range(len(frames))]
    assert max(diffs) > 60


def test_say_from_stdin_and_errors(tmp_path, monkeypatch, capsys):
    import io
    import sys

    out = tmp_path / "hallo.gif"
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"Hallo")))
    assert main(["-q", "say", "-", "-o", str(out), "--size", "48x36", "--fps", "10"]) == 0
    assert read_frames(out).shape[0] >= 3
    assert main(["say", "   ", "-o", str(tmp_path / "x.mp4")]) == 2
    assert main(["say", "Hallo", "--voice", "xx-none", "-o", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "empty" in err[0] and "voice" in err[1]
    assert not (tmp_path / "x.mp4").exists()


# ---- "Mama baut eine Mauer": the mouth opens on the vowels and closes on the bilabials ----


def mouth_box(model, size):
    """Pixel box between nose and chin, over the central third of the mouth width."""
    from festvis.render import RenderOptions, model_scene

    cam = model_scene(model, RenderOptions(size=size)).camera
    lm = model.landmarks
    rest = model.points(model.alpha_of("_"))
    names = ["lip_corner_left", "lip_corner_right", "subnasale", "pogonion"]
    (lx, _), (rx, _), (_, nose_y), (_, chin_y) = cam.project(rest[[lm[n] for n in names]], size)
    width, cx = abs(lx - rx), (lx + rx) / 2
    return (slice(int(nose_y) + 2, int(chin_y)), slice(int(cx - width / 6), int(cx + width / 6)))


def cavity_height(frame, box) -> float:
    """Mean number of dark (mouth cavity) pixels per column inside ``box``."""
    lum = frame[box].astype(float).mean(axis=2)
    return float((lum < 60).sum(axis=0).mean())


def test_mama_open_vowel_and_lip_closure(tmp_path):
    from festvis.model import load_model
    from festvis.phonesets import canonicalize
    from festvis.readers import read

    size = (320, 240)
    out, segs = tmp_path / "mama.mp4", tmp_path / "mama.lab"
    assert main(["-q", "say", "Mama baut eine Mauer", "-o", str(out), "--size", "320x240",
                 "--segments", str(segs)]) == 0
    frames = read_frames(out)  # the video as written, decoded again
    utt = canonicalize(read(segs), "espeak_de")
    box = mouth_box(load_model(), size)

    def frames_of(phones, skip_first=False):
        spans = [s for s in utt.segments if s.phone in phones]
        if skip_first:  # the initial /m/ comes from the closed rest position: not a test
            spans = [s for s in spans if s.start > 0]
        return [k for s in spans for k in range(len(frames)) if s.start <= k / FPS < s.end]

    open_k = max(frames_of({"a", "a:", "aU"}), key=lambda k: cavity_height(frames[k], box))
    closed_k = min(frames_of({"m", "b", "p"}, skip_first=True),
                   key=lambda k: cavity_height(frames[k], box))
    h_open = cavity_height(frames[open_k], box)
    h_closed = cavity_height(frames[closed_k], box)
    assert h_open >= 3.0       # the open vowel shows the dark mouth cavity
    assert h_closed <= 0.5     # the closure shows (almost) no cavity between the lips
    region_open = frames[open_k][box].astype(int)
    region_closed = frames[closed_k][box].astype(int)
    assert np.abs(region_open - region_closed).mean() > 15  # clearly different mouths
    # EVERY bilabial closes, in every frame of its occlusion (not just the most closed
    # one): the m m b m of "Mama baut eine Mauer", each shown by at least one frame
    bilabials = [s for s in utt.segments if s.phone in {"m", "b", "p"}]
    assert [s.phone for s in bilabials] == ["m", "m", "b", "m"]
    for seg in bilabials:
        ks = [k for k in range(len(frames)) if seg.start <= k / FPS < seg.end]
        assert ks, seg
        heights = [cavity_height(frames[k], box) for k in ks]
        assert max(heights) <= 0.5, (seg, ks, heights)


def test_say_is_deterministic(tmp_path):
    """Same text and options: byte-identical video (espeak-ng, curves, frames, encoder)."""
    outs = [tmp_path / f"run{k}.mp4" for k in range(2)]
    for out in outs:
        assert main(["-q", "say", "Guten Tag", "-o", str(out), "--size", "64x48"]) == 0
    assert outs[0].read_bytes() == outs[1].read_bytes()
