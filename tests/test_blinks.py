"""Eye blinks: seeded, at a natural rate, the same every run, off with --no-blinks, and never
in the curves.

The video tests render real MP4s through the CLI (front view, the face framed) and read the
eye region back: a closed lid covers the iris and pupil (dark pixels), so the dark share of
the eye box drops during a blink.
"""

from __future__ import annotations

import numpy as np
import pytest

from festvis.cli import main
from festvis.render.blinks import (
    DURATION_S,
    MIN_GAP_S,
    RATE_PER_MIN,
    blink_schedule,
    frame_weights,
    lid_closure,
)
from festvis.render.probe import read_frames

PHO = "_ 200\na: 400\nm 100\na: 300\n_ 200\n" * 6  # 7.2 s


def test_the_schedule_is_seeded_natural_and_the_same_every_time():
    a, b = blink_schedule(600.0), blink_schedule(600.0)
    assert a == b and blink_schedule(600.0, seed=1) != a
    per_min = len(a) / 10.0
    assert 0.8 * RATE_PER_MIN < per_min < 1.2 * RATE_PER_MIN
    starts = np.array([s for s, _ in a])
    lengths = np.array([n for _, n in a])
    assert np.all(np.diff(starts) >= MIN_GAP_S)
    assert DURATION_S[0] <= lengths.min() and lengths.max() <= DURATION_S[1]
    w = lid_closure(np.arange(0, 60, 0.001), blink_schedule(60.0))
    assert w.max() == pytest.approx(1.0, abs=1e-3) and w.min() == 0.0
    np.testing.assert_array_equal(frame_weights(250, 25.0), frame_weights(250, 25.0))


def eye_darkness(frames: np.ndarray, model, options) -> np.ndarray:
    """Per frame: the share of dark pixels (iris, pupil) in a box round the right eye."""
    from festvis.render import model_scene

    cam = model_scene(model, options).camera
    rest = model.points(model.alpha_of("_"))
    lm = model.landmarks
    inner, outer = (cam.project(rest[lm[n]][None], options.size)[0]
                    for n in ("eye_right_inner", "eye_right_outer"))
    x0, x1 = sorted((int(inner[0]), int(outer[0])))
    y = int(0.5 * (inner[1] + outer[1]))
    h = max(3, (x1 - x0) // 3)
    box = frames[:, y - h:y + h, x0:x1].astype(int)
    return (box.max(axis=3) < 110).mean(axis=(1, 2))


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("blinks")
    pho = tmp / "long.pho"
    pho.write_text(PHO, encoding="utf-8")
    out = {}
    for name, extra in (("a", []), ("b", []), ("off", ["--no-blinks"])):
        path = tmp / f"{name}.mp4"
        assert main(["-q", "render", str(pho), "--silent", "--frame", "face", "--size",
                     "320x320", "-o", str(path), *extra]) == 0
        out[name] = path
    return out


def test_blinks_show_in_the_video_and_are_the_same_every_run(videos):
    from festvis.model import load_model
    from festvis.render import RenderOptions

    model = load_model()
    options = RenderOptions(framing="face", size=(320, 320))
    on, off = (read_frames(videos[k]) for k in ("a", "off"))
    assert videos["a"].read_bytes() == videos["b"].read_bytes()  # identical runs
    dark_on, dark_off = eye_darkness(on, model, options), eye_darkness(off, model, options)
    weights = frame_weights(len(on), 25.0)
    closed = weights > 0.8
    assert closed.sum() >= 1 and (weights == 0).sum() > 0.8 * len(on)
    # eyes open: the iris shows; lids closed: it is covered
    assert dark_off.min() > 0.05
    assert dark_on[closed].max() < 0.5 * dark_off[closed].min()
    assert np.abs(dark_on[weights == 0] - dark_off[weights == 0]).max() < 0.02


def test_blinks_leave_the_curves_alone(tmp_path):
    pho = tmp_path / "x.pho"
    pho.write_text(PHO, encoding="utf-8")
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["-q", "curves", str(pho), "-o", str(a)]) == 0
    assert main(["-q", "render", str(pho), "--silent", "--size", "64x48", "--fps", "5", "-o",
                 str(tmp_path / "v.mp4")]) == 0
    assert main(["-q", "curves", str(pho), "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert "blink" not in a.read_text().splitlines()[0].lower()


def test_batch_blinks_by_default_and_not_with_no_blinks(tmp_path):
    """``festvis batch`` videos blink as ``render``'s do; ``--no-blinks`` keeps the eyes open
    and is part of each item's configuration (so the switch re-makes the items)."""
    import json

    from festvis.model import load_model
    from festvis.render import RenderOptions

    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "long.pho").write_text(PHO, encoding="utf-8")
    manifest = folder / "m.csv"
    manifest.write_text("id,input,condition,size,fps\nb,long.pho,v,320x320,25\n",
                        encoding="utf-8")
    frames, params = {}, {}
    for name, extra in (("on", []), ("off", ["--no-blinks"])):
        out = tmp_path / name
        assert main(["-q", "batch", str(manifest), "-o", str(out), "--jobs", "1",
                     *extra]) == 0
        frames[name] = read_frames(out / "b.mp4")
        (record,) = json.loads((out / "results.json").read_text(encoding="utf-8"))["items"]
        params[name] = record["params"]
    assert params["on"]["blinks"] is True and params["off"]["blinks"] is False
    model, options = load_model(), RenderOptions(size=(320, 320))
    dark_on, dark_off = (eye_darkness(frames[k], model, options) for k in ("on", "off"))
    weights = frame_weights(len(frames["on"]), 25.0)
    closed = weights > 0.8
    assert closed.sum() >= 1 and dark_off.min() > 0.02
    assert dark_on[closed].max() < 0.5 * dark_off[closed].min()
    assert np.abs(dark_on[weights == 0] - dark_off[weights == 0]).max() < 0.02
