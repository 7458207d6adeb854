"""``festvis render`` and ``festvis model show`` on the bundled head, read back."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from conftest import require_tool
from scipy.io import wavfile

from festvis.cli import main
from festvis.render.probe import probe, read_audio_track, read_frames

SIZE = "96x72"


@pytest.fixture(scope="module")
def model():
    from festvis.model import load_model

    return load_model()


#: The default background, #6b737a (festvis.render.animate.DEFAULT_BACKGROUND).
GREY = (107, 115, 122)


def background_fraction(frame: np.ndarray, rgb=GREY, tol: int = 6) -> float:
    return float(np.all(np.abs(frame.astype(int) - rgb) <= tol, axis=2).mean())


def tone(path: Path, seconds: float, rate: int = 16000) -> Path:
    t = np.arange(round(seconds * rate)) / rate
    wavfile.write(path, rate, (0.3 * np.sin(2 * np.pi * 200 * t) * 32767).astype(np.int16))
    return path


# ---- render ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", [
    "pho/mbrolav_de1_w1.pho",
    "textgrid/polyglotdb_maus_test.TextGrid",
    "festival/merlin_testutt_001.utt",
    "htk/merlin_testutt_001_mono.lab",
    "htk/emuwebapp_dfg91_s1em_0666.MAU",
])
def test_render_every_input_format(realdata, tmp_path, name):
    """Each reader's real file renders to PNG frames covering its segments."""
    from festvis.phonesets import canonicalize
    from festvis.readers import read

    src = realdata / name
    out = tmp_path / "frames"
    status = main(["-q", "render", str(src), "-o", f"{out}/", "--size", SIZE, "--fps", "10",
                   "--unknown", "warn"])
    assert status == 0
    utt = canonicalize(read(src), unknown="warn")
    files = sorted(out.iterdir())
    assert len(files) == max(1, round(utt.end * 10))
    first = iio.imread(files[0])
    assert first.shape == (72, 96, 3)
    # a face in the middle, background (grey) around it
    assert 0.2 < background_fraction(first) < 0.9
    assert background_fraction(first[28:44, 40:56]) < 0.05


def test_render_mp4_with_audio(realdata, tmp_path):
    src = realdata / "pho" / "mbrolav_de1_w1.pho"
    from festvis.readers import read

    end = read(src).end
    wav = tone(tmp_path / "speech.wav", end)
    out = tmp_path / "w1.mp4"
    assert main(["-q", "render", str(src), "--audio", str(wav), "-o", str(out),
                 "--size", SIZE, "--view", "three-quarter", "--background", "black",
                 "--fps", "10"]) == 0
    info = probe(out)
    assert info.codecs("video") == ["h264"] and info.codecs("audio") == ["aac"]
    n = max(1, round(end * 10))
    assert info.n_frames == n and info.fps == 10
    assert info.audio_duration == pytest.approx(n / 10, abs=0.07)
    frame = read_frames(out)[0]
    assert background_fraction(frame, (0, 0, 0), tol=12) > 0.2  # black background kept


def test_render_with_the_pyrender_backend(realdata, tmp_path):
    src = realdata / "pho" / "mbrolav_de1_w1.pho"
    outs = {}
    for backend in ("moderngl", "pyrender"):
        out = tmp_path / backend
        assert main(["-q", "render", str(src), "-o", f"{out}/", "--size", SIZE, "--fps", "2",
                     "--backend", backend, "--antialias", "msaa", "--shading", "pixel"]) == 0
        outs[backend] = [iio.imread(p).astype(int) for p in sorted(out.iterdir())]
    assert len(outs["moderngl"]) == len(outs["pyrender"]) > 2
    for a, b in zip(outs["moderngl"], outs["pyrender"], strict=True):
        # the same shading model: the same frames, but for rounding and moderngl's
        # polynomial sRGB and gamma curves (1 level; measured 0.19 % of the values)
        assert np.abs(a - b).max() <= 1 and np.mean(a != b) < 5e-3


def test_render_warns_on_mismatched_audio(realdata, tmp_path, capsys):
    src = realdata / "pho" / "mbrolav_de1_w1.pho"
    wav = tone(tmp_path / "long.wav", 12.0)
    out = tmp_path / "long.gif"
    assert main(["render", str(src), "--audio", str(wav), "-o", str(out), "--size", "48x36",
                 "--fps", "5"]) == 0
    err = capsys.readouterr().err
    assert "no sound" in err  # a GIF has no audio track, said so


def test_render_mismatch_note_for_video(realdata, tmp_path, capsys):
    src = realdata / "pho" / "mbrolav_de1_w1.pho"
    wav = tone(tmp_path / "long.wav", 12.0)
    out = tmp_path / "long.mp4"
    assert main(["render", str(src), "--audio", str(wav), "-o", str(out), "--size", "48x36",
                 "--fps", "5"]) == 0
    err = capsys.readouterr().err
    assert "holds its last pose" in err
    assert probe(out).n_frames == 60  # the video follows the 12 s recording, not the 6 s


@pytest.mark.parametrize(("extra", "message"), [
    (["-o", "out.txt"], "cannot write"),
    (["-o", "out.mp4", "--size", "95x72"], "even width"),
    (["-o", "out.mp4", "--size", "big"], "WIDTHxHEIGHT"),
    (["-o", "out.mp4", "--background", "nocolour"], "colour"),
    (["-o", "out.mp4", "--fps", "0"], "frame rate"),
    (["-o", "out.mp4", "--audio", "missing.wav"], "no such audio file"),
])
def test_render_user_errors(realdata, tmp_path, capsys, extra, message):
    src = realdata / "pho" / "mbrolav_de1_w1.pho"
    args = [a if not a.startswith("out.") and a != "missing.wav" else str(tmp_path / a)
            for a in extra]
    assert main(["render", str(src), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not any(p.name.startswith("out") for p in tmp_path.iterdir())


def test_render_with_mbrola_speech(realdata, tmp_path):
    """--mbrola: MBROLA speaks the .pho, and that speech is the video's soundtrack."""
    from festvis.readers import read

    require_tool("mbrola", "the MBROLA synthesizer (apt: mbrola mbrola-de1)")
    src = realdata / "pho" / "mbrolav_de1_w1.pho"
    out = tmp_path / "w1.mp4"
    assert main(["-q", "render", str(src), "--mbrola", "de1", "-o", str(out),
                 "--size", "64x48", "--fps", "10"]) == 0
    info = probe(out)
    assert info.codecs("audio") == ["aac"] and info.audio_rate == 16000
    n = round(read(src).end * 10)
    assert info.n_frames == n
    assert info.audio_duration == pytest.approx(n / 10, abs=1 / 10)
    assert np.sqrt(np.mean(read_audio_track(out) ** 2)) > 0.02  # speech, not silence


def test_render_mbrola_needs_pho(realdata, tmp_path, capsys):
    src = realdata / "textgrid" / "polyglotdb_maus_test.TextGrid"
    assert main(["render", str(src), "--mbrola", "de1", "-o", str(tmp_path / "x.mp4")]) == 2
    assert "--mbrola" in capsys.readouterr().err


# ---- model show -----------------------------------------------------------------------------


def test_model_show_one_viseme(tmp_path, model):
    rest = tmp_path / "rest.png"
    open_a = tmp_path / "a.png"
    assert main(["-q", "model", "show", "-o", str(rest), "--size", "120x120"]) == 0
    assert main(["-q", "model", "show", "--viseme", "a:", "-o", str(open_a),
                 "--size", "120x120"]) == 0
    a, b = iio.imread(rest), iio.imread(open_a)
    assert a.shape == (120, 120, 3)
    assert 0.2 < background_fraction(a) < 0.9
    assert np.abs(a.astype(int) - b.astype(int)).max() > 50  # the mouth moved


def test_model_show_contact_sheet(tmp_path, model):
    out = tmp_path / "sheet.png"
    assert main(["-q", "model", "show", "--all", "-o", str(out), "--size", "64x64",
                 "--columns", "10"]) == 0
    sheet = iio.imread(out)
    n = len(model.viseme_labels)
    rows = -(-n // 10)
    assert sheet.shape[1] == 640
    assert sheet.shape[0] > rows * 64  # tiles plus label strips
    # each row's label strip has dark text pixels
    tile_h = sheet.shape[0] // rows
    strip = sheet[tile_h - (tile_h - 64):tile_h]
    assert (np.abs(strip.astype(int) - GREY).max(axis=2) > 80).sum() > 20


def test_model_show_chosen_visemes_and_framing(tmp_path, model):
    out = tmp_path / "some.png"
    assert main(["-q", "model", "show", "--viseme", "_", "a:", "ama", "-o", str(out),
                 "--size", "64x64", "--frame", "mouth", "--columns", "3"]) == 0
    sheet = iio.imread(out)
    assert sheet.shape[1] == 3 * 64
    tiles = [sheet[:64, k * 64:(k + 1) * 64].astype(int) for k in range(3)]
    # a mouth close-up: skin everywhere, hardly any background
    assert all(background_fraction(t.astype(np.uint8)) < 0.2 for t in tiles)
    # the open vowel differs from rest far more than the closure (jaw lowered, lips shut) does
    rest, open_a, closed = tiles
    assert np.abs(open_a - rest).mean() > 2 * np.abs(closed - rest).mean()


@pytest.mark.parametrize("view", ["front", "profile", "three-quarter"])
def test_model_show_views_put_the_nose_where_the_camera_says(tmp_path, model, view):
    """The rendered nose tip lies where the view's camera projects the model's nose tip."""
    from festvis.render import RenderOptions, model_scene

    out = tmp_path / f"{view}.png"
    assert main(["-q", "model", "show", "-o", str(out), "--size", "160x160", "--view", view,
                 "--frame", "face"]) == 0
    img = iio.imread(out).astype(int)
    cam = model_scene(model, RenderOptions(size=(160, 160), view=view, framing="face")).camera
    rest = model.points(model.alpha_of("_"))
    nose = cam.project(rest[model.landmarks["nose_tip"]][None], (160, 160))[0]
    root = cam.project(rest[model.landmarks["nose_root"]][None], (160, 160))[0]
    assert 0 < nose[0] < 160 and 0 < nose[1] < 160
    if view == "front":
        assert abs(nose[0] - 80) < 3  # the nose on the vertical midline
    elif view == "profile":
        # seen from the speaker's right the face looks right: at the nose tip's row the
        # head's rightmost pixel is the nose tip
        row = img[int(nose[1])]
        skin = np.nonzero(np.any(np.abs(row - GREY) > 6, axis=1))[0]
        assert abs(skin.max() - nose[0]) <= 3
        assert nose[0] > root[0]
    else:
        # three-quarter: the face turns right (the nose tip right of the nose root), a head
        # pixel lies just inside the projected tip, and the head reaches to the tip at its
        # row (the far cheek of the MakeHuman head can reach a little beyond the nose)
        assert nose[0] > root[0]
        at = np.nonzero(np.any(np.abs(img[int(nose[1])] - GREY) > 6, axis=1))[0]
        assert at.max() >= nose[0] - 3
        assert np.any(np.abs(img[int(nose[1]), round(nose[0]) - 1] - GREY) > 6)


def test_model_show_errors(tmp_path, capsys):
    assert main(["model", "show", "--viseme", "nonsense", "-o", str(tmp_path / "x.png")]) == 2
    assert main(["model", "show", "--alpha", "jaw9=1", "-o", str(tmp_path / "x.png")]) == 2
    assert main(["model", "show", "-o", str(tmp_path / "x.mp4")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 3
    assert not list(tmp_path.iterdir())
