"""One renderer for the videos of a scene: a batch worker's items share it.

Inside ``sharing()`` (a batch's workers), ``pooled_renderer`` keeps the renderer of a
video for the next video of the very same scene object (which ``animate`` then keeps per
model and look), so that a worker making one short stimulus after another makes its
renderer, its buffers and the picture of the fixed triangles once. The frames of every
video must stay the bytes a new renderer draws; outside ``sharing()`` nothing is kept.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from festvis.model import load_model
from festvis.render import RenderOptions, reuse
from festvis.render.animate import _frame_job, iter_frames, model_channels
from festvis.render.base import create_renderer
from festvis.render.moderngl_backend import ModernGLRenderer, forget_shared_context
from festvis.render.parallel import render_frames
from festvis.render.reuse import pooled_renderer, sharing

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

OPTIONS = RenderOptions(size=(160, 120))


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(autouse=True)
def _sharing(request):
    """Each test inside a batch's sharing block (but those about being outside one);
    what it kept is released after it."""
    if "outside" in request.node.name:  # these tests are about no block being open
        yield
        return
    with sharing():
        yield
    assert reuse._IDLE == [] and len(reuse._SCENES) == 0


def _speech(model, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    walk = np.clip(np.cumsum(rng.normal(0.0, 0.35, (n, 6)), axis=0), -2.5, 2.5)
    return model_channels(model, walk)


def _blink(n: int, at: int) -> np.ndarray:
    """The lids closing at frame ``at`` (and opening again, or still closing at the end)."""
    blink = np.zeros(n)
    shape = np.array([0.4, 1.0, 1.0, 0.3])
    blink[at:at + 4] = shape[:len(blink[at:at + 4])]
    return blink


def _video(model, seed: int, n: int = 14, pixel_format: str = "yuv420p",
           options: RenderOptions = OPTIONS, blink_at: int | None = None):
    """A job for a short video (the lids close once) and its frames from a new renderer."""
    at = seed % 7 if blink_at is None else blink_at
    job = _frame_job(model, _speech(model, n, seed), options, _blink(n, at), pixel_format)
    with create_renderer(job.scene, "moderngl") as renderer:
        return job, [f.copy() for f in render_frames(job, renderer, range(n))]


def _pooled(job) -> tuple[object, list[np.ndarray]]:
    with pooled_renderer(job.scene, "moderngl") as renderer:
        return renderer, [f.copy() for f in render_frames(job, renderer, range(job.n_frames))]


def _same_frames(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("pixel_format, antialias", [
    ("yuv420p", "fxaa"), ("rgb24", "fxaa"), ("yuv420p", "none"), ("yuv420p", "msaa")])
def test_videos_after_one_another_are_the_frames_of_new_renderers(model, pixel_format,
                                                                  antialias):
    options = replace(OPTIONS, antialias=antialias)
    # the second video ends with the lids closing, the third begins with them open again
    videos = [_video(model, seed, pixel_format=pixel_format, options=options, blink_at=at)
              for seed, at in ((3, 5), (11, 12), (3, None), (20, 0))]
    scenes = {id(job.scene) for job, _ in videos}
    assert len(scenes) == 1  # one scene for the model's videos of one look
    reuse.forget()
    used = []
    for job, fresh in videos:
        renderer, frames = _pooled(job)
        used.append(renderer)
        assert _same_frames(frames, fresh)
    assert all(r is used[0] for r in used)  # one renderer went on from video to video
    assert used[0].can_go_on()
    reuse.forget()
    assert not used[0].can_go_on()  # closed


def test_the_picture_is_drawn_once_for_all_the_videos(model, monkeypatch):
    redrawn = []
    start = ModernGLRenderer._start_from_fixed

    def counted(self, vertices, normals):
        held = self._fixed_held
        start(self, vertices, normals)
        redrawn.append(self._fixed_held is not held)

    reuse.forget()
    monkeypatch.setattr(ModernGLRenderer, "_start_from_fixed", counted)
    for seed in (1, 2, 3):
        _pooled(_frame_job(model, _speech(model, 10, seed), OPTIONS, None, "yuv420p"))
    assert len(redrawn) == 30 and sum(redrawn) == 1


def test_iter_frames_reuses_the_renderer_and_keeps_the_bytes(model):
    alphas = [_speech(model, 12, seed) for seed in (4, 9)]
    made = []
    real = reuse.create_renderer

    def counting(scene, backend="moderngl"):
        made.append(scene)
        return real(scene, backend)

    reuse.forget()
    try:
        reuse.create_renderer = counting
        pooled = [[f.copy() for f in iter_frames(model, a, OPTIONS, pixel_format="yuv420p")]
                  for a in alphas]
        assert len(made) == 1
        fresh = []
        for a in alphas:
            reuse.forget()
            fresh.append([f.copy() for f in iter_frames(model, a, OPTIONS,
                                                        pixel_format="yuv420p")])
        assert len(made) == 3
    finally:
        reuse.create_renderer = real
    assert all(_same_frames(p, f) for p, f in zip(pooled, fresh, strict=True))


def test_another_scene_gets_another_renderer_and_few_are_kept(model):
    reuse.forget()
    jobs = [_frame_job(model, _speech(model, 4, 1), replace(OPTIONS, view=view), None,
                       "yuv420p") for view in ("front", "profile", "three-quarter")]
    renderers = [_pooled(job)[0] for job in jobs]
    assert len({id(r) for r in renderers}) == 3
    # the two most recent are kept for their scenes; the oldest was closed
    assert not renderers[0].can_go_on()
    assert renderers[1].can_go_on() and renderers[2].can_go_on()
    assert _pooled(jobs[2])[0] is renderers[2]
    assert _pooled(jobs[0])[0] is not renderers[0]


def test_a_video_that_fails_or_stops_early_closes_its_renderer(model):
    reuse.forget()
    job = _frame_job(model, _speech(model, 6, 2), OPTIONS, None, "yuv420p")
    with pytest.raises(RuntimeError, match="stopped"), \
            pooled_renderer(job.scene, "moderngl") as renderer:
        next(render_frames(job, renderer, range(6)))
        raise RuntimeError("stopped")
    assert not renderer.can_go_on()
    made = []
    real = reuse.create_renderer

    def keeping(scene, backend="moderngl"):
        made.append(real(scene, backend))
        return made[-1]

    try:
        reuse.create_renderer = keeping
        frames = iter_frames(model, _speech(model, 6, 2), OPTIONS, pixel_format="yuv420p")
        next(frames)
        frames.close()  # the caller left after the first frame
    finally:
        reuse.create_renderer = real
    assert len(made) == 1 and not made[0].can_go_on()  # closed, not kept
    assert reuse._IDLE == []


def test_a_renderer_with_other_settings_or_a_dead_context_is_not_reused(model,
                                                                        monkeypatch):
    reuse.forget()
    job = _frame_job(model, _speech(model, 4, 3), OPTIONS, None, "yuv420p")
    first = _pooled(job)[0]
    monkeypatch.setattr(ModernGLRenderer, "FIXED_LAYER", False)  # e.g. the benchmark's old
    assert not first.can_go_on()
    second = _pooled(job)[0]
    assert second is not first and second._vao_fixed is None
    monkeypatch.setattr(ModernGLRenderer, "FIXED_LAYER", True)
    third = _pooled(job)[0]
    assert third is not second
    forget_shared_context()  # as after another EGL client ended the display
    assert not third.can_go_on()
    assert _pooled(job)[0] is not third


def test_outside_a_batch_nothing_is_kept(model):
    alpha = _speech(model, 4, 6)
    assert not reuse.is_sharing()
    job = _frame_job(model, alpha, OPTIONS, None, "yuv420p")
    assert _frame_job(model, alpha, OPTIONS, None, "yuv420p").scene is not job.scene
    alone = _pooled(job)[0]
    assert not alone.can_go_on()  # closed after its video
    with sharing():
        job = _frame_job(model, alpha, OPTIONS, None, "yuv420p")
        assert _frame_job(model, alpha, OPTIONS, None, "yuv420p").scene is job.scene
        kept = _pooled(job)[0]
        assert kept.can_go_on() and _pooled(job)[0] is kept
    assert not kept.can_go_on()  # the block ended: closed, as at the end of a batch
    assert reuse._IDLE == [] and len(reuse._SCENES) == 0


def test_a_colour_given_as_a_list_is_still_drawn(model):
    """An option that cannot be a key (a list for the background) makes its scene anew."""
    options = replace(OPTIONS, background=[0.2, 0.3, 0.4])
    alpha = _speech(model, 3, 8)
    frames = list(iter_frames(model, alpha, options, pixel_format="yuv420p"))
    assert len(frames) == 3 and len(reuse._SCENES) == 0


def test_the_comparison_grid_is_never_kept():
    from festvis.render.moderngl_backend import GridRenderer

    assert GridRenderer.can_go_on is not ModernGLRenderer.can_go_on
    assert GridRenderer.can_go_on(object.__new__(GridRenderer)) is False


def test_a_renderer_returned_outside_any_block_is_closed(model):
    """Where the last sharing block ended in another thread while a video was drawn, its
    renderer is closed when it comes back, not kept."""
    job = _frame_job(model, _speech(model, 3, 9), OPTIONS, None, "yuv420p")
    renderer = create_renderer(job.scene, "moderngl")
    assert not reuse.is_sharing() and renderer.can_go_on()
    reuse._keep_idle("moderngl", renderer)
    assert not renderer.can_go_on() and reuse._IDLE == []
