"""The video pipeline: encoding overlapped with rendering, and antialiasing by FXAA.

The writer thread must not change a byte of the video, must report ffmpeg's failure in
the caller's thread, and must not see a frame the caller changes after handing it over.
Comparisons are antialiased by FXAA instead of 4x multisampling: the frames differ only
along edges, by the amounts stated here.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from festvis.errors import ToolError
from festvis.render.video import EncoderSettings, FrameWriter
from tests.test_video import FPS, H, W, frames, tone

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

ENCODER = EncoderSettings(threads=1)  # reproducible bytes


def _write(path, images, *, overlap: bool, audio=None, reuse: bool = False) -> bytes:
    buffer = np.empty_like(images[0])
    with FrameWriter(path, fps=FPS, size=(W, H), audio=audio, n_frames=len(images),
                     encoder=ENCODER, overlap=overlap) as writer:
        for image in images:
            if reuse:  # one buffer, overwritten after each append
                buffer[:] = image
                writer.append(buffer)
                buffer[:] = 0
            else:
                writer.append(image)
    return path.read_bytes()


def test_overlapped_writer_writes_the_same_bytes(tmp_path):
    wav = tone(tmp_path / "a.wav", 40 / FPS)
    images = frames(40)
    serial = _write(tmp_path / "serial.mp4", images, overlap=False, audio=wav)
    overlapped = _write(tmp_path / "overlap.mp4", images, overlap=True, audio=wav)
    assert serial == overlapped
    # a frame changed by the caller right after append is encoded as it was handed over
    reused = _write(tmp_path / "reuse.mp4", images, overlap=True, audio=wav, reuse=True)
    assert reused == serial


def test_writer_thread_failure_reaches_the_caller(tmp_path):
    out = tmp_path / "broken.mp4"
    writer = FrameWriter(out, fps=FPS, size=(W, H), encoder=ENCODER)
    calls = []

    def broken(frame):
        calls.append(frame)
        raise BrokenPipeError("ffmpeg went away")

    writer._feeder._write = broken
    with pytest.raises(ToolError, match="ffmpeg failed while encoding"), writer:
        for image in frames(30):  # the error surfaces at a later append or at close
            writer.append(image)
    assert len(calls) == 1  # nothing more is written after the failure
    assert not out.exists()
    assert not list(tmp_path.iterdir())  # no temporary left behind


def test_aborted_writer_stops_its_thread(tmp_path):
    out = tmp_path / "aborted.mp4"
    with pytest.raises(RuntimeError, match="stop here"), \
            FrameWriter(out, fps=FPS, size=(W, H), encoder=ENCODER) as writer:
        for image in frames(10):
            writer.append(image)
        raise RuntimeError("stop here")
    assert not writer._feeder._thread.is_alive()
    assert not out.exists()


def test_fxaa_differs_from_msaa_only_along_edges():
    """compare's heads: FXAA against the 4x multisampling they had before.

    Measured on the bundled head at 320x240, viseme /a/: 0.9 % of the pixels differ by
    more than 16 of 255 levels (at most 122, on the silhouette), every one within 2 px
    of an edge (a 5x5 neighbourhood whose levels span more than 24 in the multisampled
    frame; 10 % of the image); 6.9 % differ at all; the mean difference is 0.43 levels.
    """
    from dataclasses import replace

    from scipy.ndimage import maximum_filter, minimum_filter

    from festvis.compare.video import head_scene
    from festvis.model import load_model
    from festvis.render.animate import mesh_normals
    from festvis.render.base import create_renderer

    model = load_model()
    scene = head_scene(model, (320, 240))
    assert scene.fxaa and scene.samples == 1
    alpha = model.alpha_of("a") if model.has_viseme("a") else np.zeros(6)
    verts = model.render_vertices(alpha[None])[0]
    normals = mesh_normals(model)(alpha)
    with create_renderer(scene) as renderer:
        fxaa = renderer.render(verts, normals).astype(int)
    with create_renderer(replace(scene, fxaa=False, samples=4)) as renderer:
        msaa = renderer.render(verts, normals).astype(int)
    diff = np.abs(fxaa - msaa).max(axis=2)
    grey = msaa.mean(axis=2)
    edges = (maximum_filter(grey, size=5) - minimum_filter(grey, size=5)) > 24
    assert np.abs(fxaa - msaa).mean() < 1.0
    big = diff > 16
    assert big.mean() < 0.02
    assert not (big & ~edges).any()
    assert (fxaa != msaa).any()  # antialiasing did change: the test measures something


def test_fxaa_box_larger_than_the_mesh_changes_no_pixel(monkeypatch):
    """FXAA runs in a box around the mesh (its bounding box's corners, projected); a
    larger box, up to the whole frame, gives the very same frames."""
    from festvis.model import load_model
    from festvis.render import RenderOptions, iter_frames
    from festvis.render.moderngl_backend import ModernGLRenderer

    model = load_model()
    rng = np.random.default_rng(3)
    alpha = np.clip(rng.normal(0.0, 0.6, (4, 6)), -2, 2)
    options = RenderOptions(size=(200, 150), view="three-quarter")
    boxed = list(iter_frames(model, alpha, options))
    monkeypatch.setattr(ModernGLRenderer, "_pixel_rect",
                        lambda self, v, size=None: (0, 0, 200, 150))
    whole = list(iter_frames(model, alpha, options))
    for a, b in zip(boxed, whole, strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(boxed[0], boxed[1])  # the frames show different poses


def test_png_frames_are_written_on_the_writer_thread_losslessly(tmp_path):
    import imageio.v3 as iio

    images = frames(12)
    buffer = np.empty_like(images[0])
    with FrameWriter(tmp_path / "seq", fps=FPS, size=(W, H)) as writer:
        for image in images:
            buffer[:] = image
            writer.append(buffer)  # copied: changing the buffer now does not matter
            buffer[:] = 0
    names = sorted(p.name for p in (tmp_path / "seq").iterdir())
    assert names == [f"frame_{k:05d}.png" for k in range(12)]
    for k, image in enumerate(images):
        assert np.array_equal(iio.imread(tmp_path / "seq" / names[k]), image)


#: FXAA as one pass with a branch (the form before the mark/smooth split of issue 16)
_FXAA_ONE_PASS = """
void main() {
    fxaa_luma();
    if (l_max - l_min < 1.0 / 32.0) {
        f_color = vec4(fxaa_m, 1.0);
        return;
    }
    SMOOTH
}
"""


def test_two_pass_fxaa_gives_the_pixels_of_one_pass_fxaa(monkeypatch):
    """FXAA marks edge pixels in the depth buffer, then blends only there (early z skips
    the flat blocks: half the cost on llvmpipe): every pixel equals that of the one-pass
    form, which branches per pixel, on the bundled head in every view."""
    from festvis.model import load_model
    from festvis.render import RenderOptions, iter_frames
    from festvis.render import moderngl_backend as mb

    smooth = mb.FXAA_SMOOTH[1]
    body = smooth[smooth.index("void main() {") + len("void main() {"):smooth.rindex("}")]
    body = body.replace("fxaa_luma();", "")
    one_pass = smooth[:smooth.index("void main() {")] + _FXAA_ONE_PASS.replace("SMOOTH", body)

    def one_pass_fxaa(self, vertices):
        ctx = self._ctx
        if not hasattr(self, "_one_pass"):
            self._one_pass = self._fxaa_pass((mb.FXAA_VERTEX, one_pass), 0.0, *self.scene.size)
        self._read_fbo.use()
        self._scene_tex.use(1)
        ctx.disable(ctx.DEPTH_TEST)
        self._one_pass[1].render(vertices=3)
        ctx.enable(ctx.DEPTH_TEST)

    model = load_model()
    rng = np.random.default_rng(5)
    alpha = np.vstack([np.zeros(6), np.asarray(model.viseme_alpha)[rng.integers(0, 20, 3)]])
    for view in ("front", "profile", "three-quarter"):
        options = RenderOptions(size=(240, 180), view=view)
        two = list(iter_frames(model, alpha, options))
        with monkeypatch.context() as patch:
            patch.setattr(mb.ModernGLRenderer, "_fxaa", one_pass_fxaa)
            one = list(iter_frames(model, alpha, options))
        plain = list(iter_frames(model, alpha, RenderOptions(size=(240, 180), view=view,
                                                             antialias="none")))
        for a, b, c in zip(two, one, plain, strict=True):
            assert np.array_equal(a, b)
            assert not np.array_equal(a, c)  # FXAA did smooth something


def test_polynomial_srgb_and_gamma_keep_the_frames_within_a_level():
    """The shaders decode the texture's sRGB and encode the output gamma with polynomials
    instead of pow (1.6 ms less CPU a frame at 640x480 on llvmpipe). Against the exact
    curves on the bundled head (320x240, front/profile/three-quarter, vertex and pixel
    shading; measured): without antialiasing at most 1 level, on about 0.5 % of the
    pixels; with FXAA, whose edge test can flip at a level's difference, about 0.55 % of
    the pixels differ, and under 0.01 % by more than one level."""
    from festvis.model import load_model
    from festvis.render import RenderOptions, iter_frames
    from festvis.render import moderngl_backend as mb

    model = load_model()
    rng = np.random.default_rng(5)
    alpha = np.vstack([np.zeros(6), np.asarray(model.viseme_alpha)[rng.integers(0, 20, 3)]])
    for antialias in ("none", "fxaa"):
        for view in ("front", "three-quarter"):
            for shading in ("vertex", "pixel"):
                options = RenderOptions(size=(320, 240), view=view, antialias=antialias,
                                        shading=shading)
                approx = np.stack(list(iter_frames(model, alpha, options))).astype(int)
                exact_shaders, mb.SHADERS = mb.SHADERS, mb.SHADERS_EXACT
                try:
                    exact = np.stack(list(iter_frames(model, alpha, options))).astype(int)
                finally:
                    mb.SHADERS = exact_shaders
                diff = np.abs(approx - exact).max(axis=3)
                assert (diff > 0).any()  # the polynomials are in use: not pow
                assert (diff > 0).mean() < 0.01
                if antialias == "none":
                    assert diff.max() <= 1
                else:
                    assert (diff > 1).mean() < 1e-4


def test_a_video_is_made_with_one_blas_thread(tmp_path, monkeypatch):
    """render_animation limits BLAS to one thread while it runs (the renderers and the
    encoder use the cores) and gives the process its threads back afterwards."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from festvis.model import load_model
    from festvis.render import RenderOptions, render_animation, video

    def blas_threads() -> list[int]:
        return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]

    seen = []
    append = video.FrameWriter.append

    def counting(self, frame, **kw):
        seen.append(blas_threads())
        return append(self, frame, **kw)

    monkeypatch.setattr(video.FrameWriter, "append", counting)
    alpha = np.zeros((3, 6))
    with threadpool_limits(limits=2, user_api="blas"):
        render_animation(load_model(), alpha, 25.0, tmp_path / "a.mp4", quiet=True,
                         options=RenderOptions(size=(64, 48)))
        assert blas_threads() and set(blas_threads()) == {2}
    assert seen and all(threads == [1] * len(threads) for threads in seen)


def test_coalesced_boxes_hold_every_pixel_of_the_bands():
    """Band boxes one above the other are drawn as one where that adds fewer than the
    spare pixels: every pixel of the bands is in a box, each merge adds at most the
    spare, and there are fewer draws."""
    from festvis.render.moderngl_backend import _coalesce

    rng = np.random.default_rng(4)
    for _ in range(50):
        x0 = rng.integers(0, 200, 12)
        bands = [(int(a), 32 * k, int(rng.integers(1, 120)), 32) for k, a in enumerate(x0)
                 if rng.random() < 0.9]
        for spare in (0, 500, 4000, 10 ** 6):
            merged = _coalesce(bands, spare)
            mask = np.zeros((32 * 12, 400), bool)
            for x, y, w, h in bands:
                mask[y:y + h, x:x + w] = True
            cover = np.zeros_like(mask)
            for x, y, w, h in merged:
                cover[y:y + h, x:x + w] = True
            assert not (mask & ~cover).any()
            extra = sum(w * h for *_, w, h in merged) - sum(w * h for *_, w, h in bands)
            assert extra <= spare * (len(bands) - len(merged))
            assert len(merged) <= len(bands)
            if spare == 0:
                assert sorted(merged) == sorted(bands)
            if spare == 10 ** 6:
                assert len(merged) <= 1 + sum(  # one box for each run of touching bands
                    b[1] != a[1] + 32 for a, b in itertools.pairwise(bands))


def _frames_unchanged_by(monkeypatch, change, seed: int, check=None):
    """The bundled head's frames (at rest and in two poses, 320x240, every view, FXAA and
    none) are the very bytes with ``change(patch, model, options)`` applied as without;
    ``check(model, options)`` runs after each plain rendering. Returns the model."""
    from festvis.model import load_model
    from festvis.render import RenderOptions, iter_frames

    model = load_model()
    rng = np.random.default_rng(seed)
    alpha = np.vstack([np.zeros(6), np.clip(rng.normal(0.0, 1.0, (2, 6)), -3, 3)])
    for view in ("front", "profile", "three-quarter"):
        for antialias in ("fxaa", "none"):
            options = RenderOptions(size=(320, 240), view=view, antialias=antialias)
            plain = list(iter_frames(model, alpha, options))
            if check is not None:
                check(model, options)
            with monkeypatch.context() as patch:
                change(patch, model, options)
                changed = list(iter_frames(model, alpha, options))
            for a, b in zip(plain, changed, strict=True):
                assert np.array_equal(a, b)
    return model


def test_triangles_drawn_nearest_first_change_no_pixel(monkeypatch):
    """The scene's triangles are ordered nearest the camera first (fewer fragments
    shaded behind the lips); the bundled head's frames are those of the model's order,
    in every view, pose and antialiasing."""
    from festvis.render import animate

    def model_order(patch, model, options):
        patch.setattr(animate, "front_to_back", lambda faces, *_: faces)
        assert np.array_equal(animate.model_scene(model, options).faces, model.faces)

    model = _frames_unchanged_by(monkeypatch, model_order, seed=11)
    assert not np.array_equal(animate.model_scene(model).faces, model.faces)


def test_fxaa_in_bands_changes_no_pixel(monkeypatch):
    """FXAA runs in one box per band of rows around the mesh's projected vertices (most of
    the background beside a head on shoulders is left out); the whole frame smoothed
    gives the very same frames, in every view, at rest and in extreme poses."""
    from festvis.model import load_model
    from festvis.render import RenderOptions, iter_frames
    from festvis.render.moderngl_backend import ModernGLRenderer

    model = load_model()
    rng = np.random.default_rng(3)
    alpha = np.vstack([np.zeros(6), np.clip(rng.normal(0.0, 1.0, (3, 6)), -3, 3)])
    used = []
    boxes = ModernGLRenderer._fxaa_boxes

    def counted(self, vertices, size=None, faces_by_corner=None):
        got = boxes(self, vertices, size, faces_by_corner)
        used.append(got)
        return got

    # every triangle drawn each frame (with the fixed triangles' picture, FXAA runs only
    # around the moving ones: tests/test_render_fixed.py)
    monkeypatch.setattr(ModernGLRenderer, "FIXED_LAYER", False)
    for view in ("front", "profile", "three-quarter"):
        for size in ((320, 240), (203, 151)):  # odd sizes: a partial last band
            options = RenderOptions(size=size, view=view)
            with monkeypatch.context() as patch:
                patch.setattr(ModernGLRenderer, "_fxaa_boxes", counted)
                banded = list(iter_frames(model, alpha, options))
            with monkeypatch.context() as patch:
                patch.setattr(ModernGLRenderer, "_fxaa_boxes",
                              lambda self, v, size=None, faces=None, s=size: [(0, 0, *s)])
                whole = list(iter_frames(model, alpha, options))
            for a, b in zip(banded, whole, strict=True):
                assert np.array_equal(a, b)
    area = [sum(w * h for _, _, w, h in got) for got in used if got is not None]
    assert len(area) == len(used)  # no fallback to one box on the bundled head
    assert max(area) < 0.8 * 320 * 240  # the bands leave background out


def test_grey_lights_send_grey_light_terms_and_change_no_pixel(monkeypatch):
    """Under grey lights (the default ones) per-vertex shading sends the diffuse and
    specular terms to the fragments as one float each (GREY_VERTEX_SHADERS: fewer values
    interpolated per fragment); the frames are the very bytes of the colour program's, in
    every view and antialiasing. Coloured lights keep the colour program."""
    from festvis.render import moderngl_backend as mb

    grey, coloured = np.full((2, 3), 3.2, "f4"), np.array([[3.2, 3.2, 3.2], [1.0, 0.9, 0.8]], "f4")
    assert mb.shader_key("vertex", grey) == "vertex-grey"
    assert mb.shader_key("vertex", coloured) == "vertex"
    assert mb.shader_key("pixel", grey) == "pixel"
    used = []
    key = mb.shader_key
    monkeypatch.setattr(mb, "shader_key", lambda *a: used.append(key(*a)) or used[-1])

    def grey_program_used(model, options):
        assert used[-1] == "vertex-grey"

    def colour_program(patch, model, options):
        patch.setitem(mb.SHADERS, "vertex-grey", mb.SHADERS["vertex"])

    _frames_unchanged_by(monkeypatch, colour_program, seed=12, check=grey_program_used)
