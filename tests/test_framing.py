"""The default framing for speech: head and shoulders, the face a third of the width or more.

Measured on renders of the bundled head (640x480, the default options): the silhouette's
width at the rows where the camera projects the eyes and the nose tip, against the frame
width; that the top of the head is inside the frame in every view; that the bottom row is
the shoulders; and that the background is the neutral grey, not white.
"""

from __future__ import annotations

import numpy as np
import pytest

from festvis.render import RenderOptions, model_scene, render_still
from festvis.render.animate import DEFAULT_BACKGROUND

SIZE = (640, 480)
GREY = np.round(np.asarray(DEFAULT_BACKGROUND) * 255).astype(int)


@pytest.fixture(scope="module")
def model():
    from festvis.model import load_model

    return load_model()


def head_mask(image: np.ndarray) -> np.ndarray:
    """Pixels that are not the background."""
    return np.abs(image.astype(int) - GREY).max(axis=2) > 6


def share_at(model, options: RenderOptions, landmark: str) -> float:
    """The silhouette's width at a landmark's image row, over the frame width."""
    mask = head_mask(render_still(model, None, options))
    cam = model_scene(model, options).camera
    rest = model.points(model.alpha_of("_"))
    row = round(cam.project(rest[model.landmarks[landmark]][None], SIZE)[0, 1])
    cols = np.nonzero(mask[row])[0]
    return (cols.max() - cols.min() + 1) / SIZE[0]


def test_default_is_head_and_shoulders_on_grey(model):
    options = RenderOptions()
    assert options.size == SIZE and options.framing == "shoulders"
    image = render_still(model, None, options)
    mask = head_mask(image)
    assert not np.all(image > 245)  # not white
    assert np.all(image[0] == GREY)  # the top row is background: the head is not cut
    top = np.nonzero(mask.any(axis=1))[0].min()
    assert 0 < top < 0.1 * SIZE[1]  # ... and close below the top edge
    assert mask[-1].mean() > 0.6  # the shoulders fill the bottom row
    # the face: at least a third of the width between the cheeks at the nose tip, and the
    # head (ears included) over 0.42 at the eyes
    assert share_at(model, options, "nose_tip") >= 1 / 3
    assert share_at(model, options, "eye_right_outer") >= 0.42


def test_the_whole_head_framing_is_smaller(model):
    """The measure tells framings apart: the whole-head framing is under the speech one."""
    assert share_at(model, RenderOptions(framing="head"), "eye_right_outer") < 0.42


@pytest.mark.parametrize("view", ["three-quarter", "profile"])
@pytest.mark.parametrize("framing", ["shoulders", "face"])
def test_no_view_cuts_off_the_top_of_the_head(model, view, framing):
    """The crown lies inside the frame in every view; so do the face and (head and
    shoulders) the whole skull; the face is centred on what shows of it."""
    size = (320, 240)
    options = RenderOptions(view=view, framing=framing, size=size)
    alpha = model.alpha_of("a:")
    mask = head_mask(render_still(model, alpha, options))
    assert not mask[0].any()  # background above the crown
    cam = model_scene(model, options).camera
    pts = model.points(alpha)
    nose, chin = (cam.project(pts[model.landmarks[n]][None], size)[0]
                  for n in ("nose_tip", "menton"))
    assert nose[0] < 0.95 * size[0] and chin[1] < 0.97 * size[1]  # the face is in
    rows = np.nonzero(mask.any(axis=1))[0]
    skull = mask[rows.min():rows.min() + 40]  # the top of the skull
    if framing == "shoulders":
        assert not skull[:, 0].any() and not skull[:, -1].any()
    else:  # the face close-up is centred on the face: about as much room right of the
        # nose as left of the crown's front
        cols = np.nonzero(skull.any(axis=0))[0]
        assert cols.min() > 0 and size[0] - 1 - nose[0] > 3


@pytest.mark.parametrize("kind", ["shoulders", "points"])
def test_a_fitted_camera_is_fitted_once_per_point_set(monkeypatch, kind):
    """Batch items and renders of one head reuse its fitted camera (fitting bisects over
    every vertex in every viseme, ~0.1 s): the same points and settings give the same
    camera without a new fit; other points, or other settings, are fitted anew."""
    from festvis.render import camera as cam

    rng = np.random.default_rng(3)
    pts = rng.normal(0.0, 5.0, (500, 3))
    fits = []
    real = {"shoulders": cam._shoulders_camera, "points": cam._fit_points_camera}[kind]

    def counted(*args):
        fits.append(args[1:])
        return real(*args)

    monkeypatch.setattr(cam, "_" + ("shoulders_camera" if kind == "shoulders"
                                    else "fit_points_camera"), counted)

    def fit(points, view="front", size=(640, 480)):
        if kind == "shoulders":
            return cam.shoulders_camera(points, 14.0, view, size)
        return cam.fit_points_camera(points, view, size)

    first = fit(pts)
    assert fit(pts.copy()) == first and len(fits) == 1  # an equal array: no new fit
    moved = pts.copy()
    moved[7, 0] += 1e-9  # one coordinate a nanometre off: a new fit
    fit(moved)
    other_view = fit(pts, "profile")
    assert len(fits) == 3 and other_view != first
    assert fit(pts, size=(320, 240)) is not None and len(fits) == 4
    # the remembered camera is the one a fresh fit gives
    assert real(np.asarray(pts), *(
        (14.0, "front", (640, 480), 0.45, 20.0, 0.05) if kind == "shoulders"
        else ("front", (640, 480), 20.0, 0.1))) == first
