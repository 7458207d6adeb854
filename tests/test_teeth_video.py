"""Upper teeth show at /i:/ and /a:/ in the decoded video, front view (issue 13).

``festvis render`` writes an MP4 of sustained vowels and a bilabial (default look: front, head
and shoulders, 640x480); the frames are read back through ffmpeg. In each frame the lip
opening is the box between the projected lip corners, from the outer upper lip down to the
midpoint of the inner lips (the upper half of the opening); a pixel there is an upper-tooth
pixel when it is bright and nearly grey (enamel, not lip, skin or mucosa). The count at the
middle of /a:/ and /i:/ must be large, and far smaller where the lips close (/m/). The same
measure on a head built without the generator's upper-lip raise (the ``raise_mm`` targets
dropped: MakeHuman's upper lip then covers the incisors) stays small: the test can fail.
"""

from __future__ import annotations

import numpy as np
import pytest

from festvis.cli import main
from festvis.render.probe import read_frames

PHO = "_ 200\na: 480\n_ 240\ni: 480\n_ 240\na 160\nm 160\na 160\n_ 200\n"
#: Upper-tooth pixels (of 640x480) that count as "the upper teeth show"; the bundled head
#: has about 80 at /a:/ and /i:/ (2-3 px rows of enamel across the incisors), without the
#: upper-lip raise under 10.
SHOW = 60


def tooth_pixels(frame: np.ndarray, model, alpha, camera, size) -> int:
    """Upper-tooth-coloured pixels inside the lip opening of ``frame`` at parameters ``alpha``."""
    pts = model.points(alpha)
    lm = model.landmarks

    def at(name: str) -> np.ndarray:
        return camera.project(pts[lm[name]][None], size)[0]

    x0, x1 = sorted((at("lip_corner_right")[0], at("lip_corner_left")[0]))
    top = at("lip_upper_outer_mid")[1]
    middle = 0.5 * (at("lip_upper_inner_mid")[1] + at("lip_lower_inner_mid")[1])
    box = frame[int(top):int(np.ceil(middle)), int(x0):int(np.ceil(x1)) + 1].astype(int)
    tooth = (box.min(axis=2) > 150) & (box.max(axis=2) - box.min(axis=2) < 45)
    return int(tooth.sum())


def _mid_frames(utt, fps: float) -> dict[str, int]:
    """The frame in the middle of the first /a:/, /i:/ and /m/."""
    out = {}
    for s in utt.segments:
        if s.phone in ("a:", "i:", "m") and s.phone not in out:
            out[s.phone] = round(0.5 * (s.start + s.end) * fps)
    return out


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("teeth")
    pho = tmp / "vowels.pho"
    pho.write_text(PHO, encoding="utf-8")
    out = tmp / "vowels.mp4"
    assert main(["-q", "render", str(pho), "--silent", "-o", str(out)]) == 0
    return pho, read_frames(out)


def test_upper_teeth_show_at_i_and_a_in_the_decoded_video(video):
    from festvis.api import compute_curves, load_head, read
    from festvis.phonesets import canonicalize
    from festvis.render import RenderOptions, model_scene

    pho, frames = video
    model = load_head()
    utt = canonicalize(read(str(pho)))
    curves = compute_curves(utt, head=model, fps=25.0)
    options = RenderOptions()
    assert frames.shape[1:3] == (options.size[1], options.size[0])
    cam = model_scene(model, options).camera
    counts = {ph: tooth_pixels(frames[k], model, curves.alpha[k], cam, options.size)
              for ph, k in _mid_frames(utt, 25.0).items()}
    print(f"\nupper-tooth pixels at mid-segment: {counts}")
    assert counts["a:"] >= SHOW and counts["i:"] >= SHOW
    # closed lips: at most a hairline of enamel between them (the model reconstructs this
    # /m/ 0.3 mm open)
    assert counts["m"] < SHOW / 3


@pytest.fixture
def unraised_head(monkeypatch):
    """The generic head built without the upper-lip raise (the targets' ``raise_mm`` dropped)."""
    from festvis.model.generic import head
    from festvis.model.generic.synthetic import load_targets

    def without_raise():
        t = load_targets()
        for spec in [t["rest"], *t["vowels"].values()]:
            spec.pop("raise_mm", None)
        return t

    monkeypatch.setattr(head, "load_targets", without_raise)
    model, _, _ = head.build_generic_head()
    return model


def test_the_measure_fails_on_a_head_whose_lip_covers_the_teeth(unraised_head):
    from festvis.render import RenderOptions, model_scene, render_still

    options = RenderOptions()
    cam = model_scene(unraised_head, options).camera
    for vowel in ("a:", "i:"):
        alpha = unraised_head.alpha_of(vowel)
        n = tooth_pixels(render_still(unraised_head, alpha, options), unraised_head, alpha, cam,
                         options.size)
        print(f"\nno upper-lip raise: {vowel} {n} upper-tooth pixels")
        assert n < SHOW / 2, (vowel, n)
