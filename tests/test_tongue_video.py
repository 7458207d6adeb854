"""The tongue on decoded video: raised between the teeth at /n/ and /l/, never seen at /m/.

Real segments (MBROLA .pho text of "Anna", "alle", "Ama" with de1-like durations, and the
segments espeak-ng, festvis's built-in German front end, gives "Anna", "alle", "Mama") go through
``compute_curves`` and the renderer into an H.264 MP4 written by ffmpeg, which is decoded
back; the front view, framed on the mouth, 640x480.

To see the tongue in the decoded frames whatever the head's palette and shading, the test
renders the bundled head with one change: the texture gets two extra bands of pure colour
and the tongue's texture coordinates point into them: green for the front 2 cm of the
tongue (apex and blade: "the tip"), blue for the rest. Everything else (geometry, the
teeth and lips that occlude the tongue, lighting, encoding) is the real pipeline.

Per frame, inside the gap between the upper and lower incisors' edges (the model's
``upper_incisor`` / ``lower_incisor`` points projected through the camera) over the middle
half of the mouth's width:

* *up*: the share of the gap's top quarter that shows tongue (tip or the rest);
* *floor*: the share of the gap's lower half that shows the tip (apex and blade).

At /n/ and /l/ the tip is at the alveolar ridge (``test_tongue.py`` holds it there in every
frame), which lies behind the upper incisors, above their edge: seen from the front the
raised front of the tongue (blade and underside) fills the gap right up to the upper teeth
and the apex has left the floor of the mouth (up high, floor low). A tongue lying on the
floor of the mouth, as in /a/ or as a model without a tongue rig renders /n/, shows its apex
low in the gap instead. During /p b m/ no tongue pixel shows anywhere in the frame (the lips
are closed in front of it). ``test_neutral_tongue_fails_the_tip_test`` renders the same /n/
without the tongue rig and shows that the measure then says "not raised": the test can fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from festvis.api import read_text
from festvis.curves import compute_curves
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.render.animate import RenderOptions, model_scene, render_animation

SIZE = (640, 480)
OPTIONS = RenderOptions(view="front", size=SIZE, framing="mouth")
#: cm from the apex back along the tongue that counts as its tip (apex and blade)
TIP_CM = 2.0
GREEN, BLUE = (0, 255, 0), (0, 0, 255)
#: the tongue is raised: at least this share of the gap's top quarter shows tongue ...
UP_MIN = 0.5
#: ... and its apex has left the floor: at most this share of the lower half shows it
FLOOR_MAX = 0.35
#: MBROLA-style segments (ms) of the three words (de1-like durations)
PHO = {
    "Anna": "_ 200\na 130\nn 80\na 160\n_ 200\n",
    "alle": "_ 200\na 130\nl 80\n@ 150\n_ 200\n",
    "Ama": "_ 200\na 130\nm 90\na 160\n_ 200\n",
}


def marked(model, rig: bool = True):
    """The model with its tongue in marker colours (and, with ``rig=False``, no rig)."""
    tex = np.asarray(model.texture)
    h, w, _ = tex.shape
    # pad: the last column repeated, so that the head's own colours never sample the
    # markers; green and blue side by side, so that a triangle between the tip and the rest
    # blends green into blue (never through another colour)
    pad, band = 8, 16
    extra = [np.repeat(tex[:, -1:], pad, axis=1),
             np.tile(np.array(GREEN, np.uint8), (h, band, 1)),
             np.tile(np.array(BLUE, np.uint8), (h, band, 1))]
    new = np.concatenate([tex, *extra], axis=1)
    width = new.shape[1]
    uv = np.asarray(model.uv, dtype=float).copy()
    uv[:, 0] *= w / width
    tongue = model.tongue_rig.vertices
    rest = model.render_mean[tongue]
    tip = tongue[rest[:, 2] > rest[:, 2].max() - TIP_CM]
    uv[tongue] = [(w + pad + band + band / 2) / width, 0.5]
    uv[tip] = [(w + pad + band / 2) / width, 0.5]
    return dataclasses.replace(model, texture=new, uv=uv,
                               tongue_rig=model.tongue_rig if rig else None)


def colour_mask(frames: np.ndarray, colour) -> np.ndarray:
    f = frames.astype(np.int32)
    k = int(np.argmax(colour))
    others = [c for c in range(3) if c != k]
    return (f[..., k] > f[..., others[0]] + 60) & (f[..., k] > f[..., others[1]] + 60)


def tongue_mask(frames: np.ndarray) -> np.ndarray:
    """Pixels of either marker or a blend of the two (green and blue well above red)."""
    f = frames.astype(np.int32)
    return np.maximum(f[..., 1], f[..., 2]) > f[..., 0] + 60


@pytest.fixture(scope="module")
def head():
    return load_model()


def render_word(model, utt, path):
    """Render to MP4 (ffmpeg), decode it; return frames, curves and the per-frame measure."""
    import imageio.v3 as iio

    curves = compute_curves(utt, model)
    render_animation(model, curves.channels(model), curves.fps, path, segments_end=utt.end,
                     options=OPTIONS, quiet=True)
    frames = iio.imread(path)
    assert len(frames) == curves.n_frames
    tip = colour_mask(frames, GREEN)
    anywhere = tongue_mask(frames)
    cam = model_scene(model, OPTIONS).camera
    pts = model.points(curves.alpha)
    upper = cam.project(pts[:, model.landmarks["upper_incisor"]], SIZE)
    lower = cam.project(pts[:, model.landmarks["lower_incisor"]], SIZE)
    corners = cam.project(pts[:, [model.landmarks["lip_corner_right"],
                                  model.landmarks["lip_corner_left"]]], SIZE)
    up, floor = np.zeros(len(frames)), np.ones(len(frames))
    for k in range(len(frames)):
        y0, y1 = int(np.rint(upper[k, 1])), int(np.rint(lower[k, 1]))
        xs = np.sort(corners[k, :, 0])
        cx, half = xs.mean(), (xs[1] - xs[0]) / 4
        cols = slice(int(cx - half), int(cx + half))
        if y1 - y0 < 4:
            continue
        quarter = max(1, (y1 - y0) // 4)
        up[k] = anywhere[k, y0:y0 + quarter, cols].mean()
        floor[k] = tip[k, (y0 + y1) // 2:y1, cols].mean()
    return curves, up, floor, anywhere.reshape(len(frames), -1).sum(axis=1)


def frames_of(curves, phone):
    seg = next(s for s in curves.utterance.segments if s.phone == phone)
    return np.flatnonzero((curves.times >= seg.start - 1e-9) & (curves.times < seg.end - 1e-9))


def pho_utt(word):
    return canonicalize(read_text(PHO[word], format="pho"))


def word_utt(source, word, tmp_path):
    """The word's segments from a .pho (``PHO``) or from espeak-ng, the built-in front end."""
    if source == "pho":
        return pho_utt(word)
    from festvis.tts.espeak import synthesize

    utt, _ = synthesize(word, wav_out=tmp_path / "w.wav")
    return canonicalize(utt, "espeak_de")


@pytest.mark.parametrize("source", ["pho", "espeak"])
@pytest.mark.parametrize("word, phone", [("Anna", "n"), ("alle", "l")])
def test_tip_shows_between_the_teeth(head, tmp_path, source, word, phone):
    curves, up, floor, _ = render_word(marked(head), word_utt(source, word, tmp_path),
                                       tmp_path / "w.mp4")
    inside = frames_of(curves, phone)
    best = inside[np.argmax(up[inside] - floor[inside])]
    assert up[best] >= UP_MIN, (word, up[inside], floor[inside])
    assert floor[best] <= FLOOR_MAX, (word, up[inside], floor[inside])
    # in the open vowel before it, where the curves have the tip lowest, the video shows
    # the apex low in the gap: not raised
    vowel = frames_of(curves, "a")
    low = vowel[np.argmin(curves.tongue[vowel, 0])]
    assert up[low] < UP_MIN or floor[low] > FLOOR_MAX, (up[vowel], floor[vowel])


def test_neutral_tongue_fails_the_tip_test(head, tmp_path):
    curves, up, floor, _ = render_word(marked(head, rig=False), pho_utt("Anna"),
                                       tmp_path / "n.mp4")
    inside = frames_of(curves, "n")
    assert not np.any((up[inside] >= UP_MIN) & (floor[inside] <= FLOOR_MAX)), \
        (up[inside], floor[inside])


@pytest.mark.parametrize("source, word", [("pho", "Ama"), ("espeak", "Mama")])
def test_no_tongue_shows_during_bilabials(head, tmp_path, source, word):
    curves, _, _, seen = render_word(marked(head), word_utt(source, word, tmp_path),
                                     tmp_path / "m.mp4")
    inside = np.concatenate([np.flatnonzero((curves.times >= s.start - 1e-9)
                                            & (curves.times < s.end - 1e-9))
                             for s in curves.utterance.segments if s.phone in ("p", "b", "m")])
    assert len(inside) >= 2
    assert seen[inside].max() <= 4, seen[inside]
    # and the measure can see a tongue: plenty of it in the open vowels
    assert seen[frames_of(curves, "a")].max() > 1000
