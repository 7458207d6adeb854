"""Triangles that no parameter moves are drawn once per video.

The bundled head keeps its skull and shoulders still (the model's ``fixed_vertices``); a
video's triangles that no channel moves go first in its scene (``fixed_first``), and the
moderngl renderer draws them once into a picture that each frame starts from, smooths
with FXAA and converts to yuv420p only around the moving triangles. Every frame must be
the very bytes of drawing all the triangles each time.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from festvis.model import load_model
from festvis.render import RenderOptions
from festvis.render.animate import _frame_job, model_channels
from festvis.render.base import create_renderer
from festvis.render.moderngl_backend import ModernGLRenderer, triangle_bands
from festvis.render.parallel import render_frames
from festvis.render.scene import fixed_first, with_fixed_first

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def model():
    return load_model()


def _speech(model, n: int = 36, seed: int = 5) -> np.ndarray:
    """(n, channels): a smooth random walk through the parameters, as speech moves."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, 0.35, (n, 6))
    return model_channels(model, np.clip(np.cumsum(steps, axis=0), -2.5, 2.5))


def test_fixed_first_puts_the_unmoved_triangles_first_in_their_order():
    # a strip of four triangles over six vertices; only vertex 5 moves
    faces = np.array([[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]])
    basis = np.zeros((2, 6, 3))
    basis[1, 5] = (0.0, 0.1, 0.0)
    ordered, n, _ = fixed_first(faces, basis)
    # triangles 1 and 2 keep their vertices, but vertex 3's normal turns with triangle 3
    assert n == 1
    assert ordered.tolist() == [[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]]
    ordered, n, _ = fixed_first(faces[::-1], basis)
    assert n == 1 and ordered.tolist() == [[0, 1, 2], [3, 5, 4], [2, 3, 4], [1, 3, 2]]
    basis[0, 0] = (0.2, 0.0, 0.0)  # now vertex 0 moves too: no triangle is fixed
    ordered, n, _ = fixed_first(faces, basis)
    assert n == 0 and ordered.tolist() == faces.tolist()
    still = np.zeros((1, 6, 3))
    assert fixed_first(faces[::-1], still)[1:] == (4, 0)
    assert fixed_first(faces[::-1], still)[0].tolist() == faces[::-1].tolist()


def test_the_bundled_head_keeps_its_skull_and_shoulders_still(model):
    fixed = model.fixed_vertices
    assert fixed.dtype == bool and fixed.shape == (model.n_vertices,)
    assert 0.3 < fixed.mean() < 0.7
    basis = np.asarray(model.channel_basis)
    assert not basis[:, fixed].any()  # exactly still, whatever the parameters
    # the lips, the jaw and the tongue move
    rest = model.render_mean
    for name in ("lip_corner_left", "lip_lower_outer_mid", "menton"):
        point = model.points(np.zeros(6))[model.landmark(name)]
        near = np.linalg.norm(rest - point, axis=1) < 0.5
        assert near.any() and not fixed[near].any(), name
    assert not fixed[model.tongue_rig.vertices].any()
    # what the points' motion gave these vertices before is under 0.7 mm in any viseme
    spread = np.einsum("nk,kvc->nvc", model.viseme_alpha,
                       model.binding.apply_linear(model.basis)[:, fixed])
    assert np.linalg.norm(spread, axis=2).max() < 0.07
    # above the eyes nothing moves, and below the neck only the cavity inside it
    top = rest[:, 1] > model.points(np.zeros(6))[model.landmark("eye_left_upper"), 1] + 2.0
    low = rest[:, 1] < model.points(np.zeros(6))[model.landmark("menton"), 1] - 4.0
    outside = low & ((rest[:, 2] > -4.0) | (rest[:, 2] < -11.0))  # the chest, the back
    assert fixed[top].all() and outside.sum() > 50 and fixed[outside].all()


def _count_pictures(monkeypatch) -> list[tuple[bool, bool]]:
    """A list that gets, for each frame a renderer draws, whether it drew its picture of
    the fixed triangles anew and whether that with the resting ones."""
    drawn = []
    start = ModernGLRenderer._start_from_fixed

    def counted(self, vertices, normals):
        held = self._fixed_held, getattr(self, "_resting_held", None)
        start(self, vertices, normals)
        drawn.append((self._fixed_held is not held[0],
                      getattr(self, "_resting_held", None) is not held[1]))

    monkeypatch.setattr(ModernGLRenderer, "_start_from_fixed", counted)
    return drawn


def _frames(job, scene, frames):
    job = replace(job, scene=scene)
    with create_renderer(scene, "moderngl") as renderer:
        return [f.copy() for f in render_frames(job, renderer, frames)]


@pytest.mark.parametrize("view, antialias, pixel_format", [
    ("front", "fxaa", "yuv420p"), ("profile", "fxaa", "rgb24"),
    ("three-quarter", "none", "yuv420p"), ("front", "none", "rgb24")])
def test_frames_from_the_fixed_picture_are_those_of_drawing_everything(
        model, monkeypatch, view, antialias, pixel_format):
    alpha = _speech(model)
    blink = np.zeros(len(alpha))
    blink[10:16] = (0.3, 0.7, 1.0, 1.0, 0.6, 0.2)  # the lids close once, and open again
    blink[16:19] = 0.1  # and rest half a frame open for three frames
    options = RenderOptions(size=(320, 240), view=view, antialias=antialias)
    job = _frame_job(model, alpha, options, blink, pixel_format)
    n = len(job.scene.faces)
    assert 0.2 * n < job.scene.fixed_faces < 0.5 * n
    assert 0.05 * n < job.scene.resting_faces < 0.2 * n  # the lids
    drawn = _count_pictures(monkeypatch)
    frames = range(len(alpha))
    layered = _frames(job, job.scene, frames)
    assert len(drawn) == len(alpha)
    fixed, resting = (sum(d) for d in zip(*drawn, strict=True))
    # the fixed picture once, at the first frame; the one with the lids also when they
    # have kept still for two frames at 0.1, and then at 0 (not when closed for two)
    assert (fixed, resting) == (1, 3)
    assert drawn[0] == (True, True) and drawn[18] == drawn[21] == (False, True)
    whole = _frames(job, replace(job.scene, fixed_faces=0, resting_faces=0), frames)
    assert len(drawn) == len(alpha)  # no picture without fixed faces
    assert all(np.array_equal(a, b) for a, b in zip(layered, whole, strict=True))


def test_the_heads_own_blinks_draw_each_picture_once(model, monkeypatch):
    from festvis.render.blinks import frame_weights

    alpha = _speech(model, n=150, seed=8)
    blink = frame_weights(len(alpha), 25.0, seed=3)
    assert 0.01 < np.mean(blink > 0) < 0.2  # a few blinks, the lids open between them
    job = _frame_job(model, alpha, RenderOptions(size=(160, 120)), blink, "yuv420p")
    drawn = _count_pictures(monkeypatch)
    _frames(job, job.scene, range(len(alpha)))
    assert [sum(d) for d in zip(*drawn, strict=True)] == [1, 1]


def test_a_frame_whose_fixed_vertices_differ_draws_them_again(model):
    """The picture is right whatever vertices come: a head moved as a whole (every fixed
    vertex too) is drawn as a renderer without the picture draws it, and so is the head
    back in place after it."""
    alpha = _speech(model, n=4)
    options = RenderOptions(size=(320, 240))
    job = _frame_job(model, alpha, options, None, "yuv420p")
    vertices = [(job.mean + np.einsum("k,kvc->vc", a, job.basis)).astype(np.float32)
                for a in job.alpha]
    normals = [job.normals(a) for a in job.alpha]
    vertices[2] = vertices[2] + np.float32(0.4)  # the whole head, 4 mm up, right and forward
    with create_renderer(job.scene, "moderngl") as layered, \
            create_renderer(replace(job.scene, fixed_faces=0), "moderngl") as whole:
        assert layered._vao_fixed is not None and whole._vao_fixed is None
        for v, n in zip(vertices, normals, strict=True):
            assert np.array_equal(layered.render(v, n), whole.render(v, n))


def test_multisampling_and_the_grid_draw_every_triangle(model):
    alpha = _speech(model, n=2)
    job = _frame_job(model, alpha, RenderOptions(size=(160, 120), antialias="msaa"), None,
                     "rgb24")
    assert job.scene.fixed_faces > 0
    with create_renderer(job.scene, "moderngl") as renderer:
        assert renderer._vao_fixed is None  # a picture per sample count is not worth it


def test_triangle_bands_hold_every_pixel_near_the_triangles():
    rng = np.random.default_rng(2)
    size = (203, 151)
    for pad in (0, 1, 6):
        centres = rng.uniform(-30, 230, (120, 2))
        corners = centres[:, None] + rng.normal(0.0, 9.0, (120, 3, 2))
        corners[:5] *= 4.0  # a few long triangles across several bands
        x, y = corners[..., 0].reshape(-1), corners[..., 1].reshape(-1)
        faces = np.arange(len(x)).reshape(-1, 3).T
        boxes = triangle_bands(x.astype(np.float32), y.astype(np.float32), faces, size, pad)
        inside = np.zeros(size[::-1], dtype=bool)
        for bx, by, bw, bh in boxes:
            assert bw > 0 and bh > 0 and bx >= 0 and by >= 0
            assert bx + bw <= size[0] and by + bh <= size[1]
            inside[by:by + bh, bx:bx + bw] = True
        # every pixel whose centre lies within pad px of a triangle's bounding box
        cols, rows = np.meshgrid(np.arange(size[0]) + 0.5, np.arange(size[1]) + 0.5)
        for tri in corners:
            lo, hi = tri.min(axis=0) - pad, tri.max(axis=0) + pad
            near = (cols >= lo[0]) & (cols <= hi[0]) & (rows >= lo[1]) & (rows <= hi[1])
            assert inside[near].all()
    far = np.array([-500.0, -400.0, -450.0], dtype=np.float32)
    assert triangle_bands(far, far, np.arange(3).reshape(3, 1), size, 6) == []


def test_the_comparison_grid_draws_every_cells_fixed_triangles_once(model, monkeypatch):
    """``festvis compare``'s grid starts each frame from one picture of all cells' fixed
    triangles: its cells are the very bytes of drawing each cell in full, also while a
    cell holds a pose, is another's twin, or has ended and holds its last pose."""
    from festvis.compare.video import GridDrawer
    from festvis.render.animate import model_scene
    from festvis.render.moderngl_backend import GridRenderer

    n = 30
    a0, a1, a2 = (_speech(model, n, seed)[:, :6] for seed in (1, 2, 3))
    a1[8:16] = a0[8:16]  # cell 1 is cell 0's twin for a while
    a2[12:] = a2[12]  # cell 2 holds its pose to the end
    hold = a0.copy()
    hold[5:20] = hold[5]
    alphas = [a0, a1, a2, hold[:22]]  # the last ends early and holds its last pose
    drawn = []
    start = GridRenderer._start_grid_from_fixed

    def counted(self):
        held = self._grid_held
        start(self)
        drawn.append(self._grid_held is not held)

    frames = {}
    for fixed in (True, False):
        with monkeypatch.context() as patch:
            patch.setattr(GridRenderer, "FIXED_LAYER", fixed)
            patch.setattr(GridRenderer, "_start_grid_from_fixed", counted)
            scene = model_scene(model, RenderOptions(size=(160, 120)))
            with GridDrawer(model, scene, 4, yuv=True) as drawer:
                assert drawer.pixel_format == "yuv420p"
                assert (drawer._renderer._nf > 0) == fixed
                frames[fixed] = [[np.concatenate([p.ravel() for p in cell]) for cell in cells]
                                 for cells in drawer.cells(alphas, n)]
    assert len(drawn) == n and sum(drawn) == 1
    for with_picture, whole in zip(frames[True], frames[False], strict=True):
        assert all(np.array_equal(a, b) for a, b in zip(with_picture, whole, strict=True))


def _edge_scene(fixed: bool, pixel_format: str):
    """A lit quad (fixed), a small triangle that moves along its right edge, and one far
    from both that moves now and then (resting), 96x64 px with FXAA."""
    from festvis.render.camera import frame_camera
    from festvis.render.scene import Scene

    quad = [(-0.9, -0.6, 0.0), (0.1, -0.6, 0.0), (0.1, 0.6, 0.0), (-0.9, 0.6, 0.0)]
    small = [(0.12, 0.0, 0.05), (0.2, 0.0, 0.05), (0.16, 0.07, 0.05)]
    lid = [(0.6, 0.3, 0.0), (0.7, 0.3, 0.0), (0.65, 0.4, 0.0)]
    vertices = np.array(quad + small + lid, dtype=np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3], [7, 8, 9], [4, 5, 6]])  # fixed, resting, moving
    camera = frame_camera(np.array([[-1.0, -0.7, -0.1], [1.0, 0.7, 0.1]]), "front", (96, 64))
    scene = Scene(faces=faces, n_vertices=len(vertices), camera=camera, size=(96, 64),
                  background=(0.1, 0.1, 0.1), fxaa=True, samples=1, pixel_format=pixel_format,
                  fixed_faces=2 if fixed else 0, resting_faces=1 if fixed else 0)
    return scene, vertices


def _edge_frames(fixed: bool, pixel_format: str) -> list[np.ndarray]:
    scene, rest = _edge_scene(fixed, pixel_format)
    normals = np.tile(np.float32([0.0, 0.0, 1.0]), (len(rest), 1))
    normals[4:7] = (0.8, 0.0, 0.6)  # lit darker than the quad
    frames = []
    with create_renderer(scene, "moderngl") as renderer:
        for k in range(40):
            v = rest.copy()
            # the small triangle runs up and down across the quad's edge
            v[4:7] += np.float32([0.04 * np.sin(0.7 * k) - 0.06, 0.5 * np.sin(0.3 * k), 0.0])
            if k in (12, 13, 14, 30):  # the resting one moves now and then
                v[7:10] += np.float32([0.05, -0.02 * k / 10, 0.0])
            frames.append(renderer.render(v, normals).copy())
    return frames


@pytest.mark.parametrize("pixel_format", ["yuv420p", "rgb24"])
def test_changes_near_a_fixed_edge_are_smoothed_as_in_a_whole_frame(monkeypatch, pixel_format):
    """FXAA looks up to 5 px into the drawn frame: the boxes around the moving triangles
    reach FXAA_REACH px beyond them (with 2 px the frames differ), and hold them where they
    were in the frame before too, and those around a resting triangle that moved are
    smoothed as well (without either, frames differ here: checked by hand)."""
    from festvis.render import moderngl_backend

    whole = _edge_frames(False, pixel_format)
    assert all(np.array_equal(a, b) for a, b in
               zip(_edge_frames(True, pixel_format), whole, strict=True))
    monkeypatch.setattr(moderngl_backend, "FXAA_REACH", 2)
    assert not all(np.array_equal(a, b) for a, b in
                   zip(_edge_frames(True, pixel_format), whole, strict=True))


def test_the_whole_grid_is_the_same_with_the_picture(model, monkeypatch):
    """render() of the whole grid, gutters included, with the heads' shoulders reaching the
    bottom of their cells (FXAA there sees the gutter): the very bytes without the picture."""
    from festvis.render.animate import mesh_normals, model_scene
    from festvis.render.moderngl_backend import GridRenderer

    alpha = _speech(model, n=4, seed=9)
    scene = model_scene(model, RenderOptions(size=(160, 120)))
    scene = with_fixed_first(scene, np.asarray(model.channel_basis))
    normals = mesh_normals(model)
    frames = {}
    for fixed in (True, False):
        monkeypatch.setattr(GridRenderer, "FIXED_LAYER", fixed)
        with GridRenderer(scene, 4, 2) as grid:
            assert (grid._nf > 0) == fixed
            frames[fixed] = []
            for k in range(len(alpha)):
                pair = [alpha[k], alpha[-1 - k], alpha[0], alpha[k]]
                v = np.concatenate([model.render_vertices(a) for a in pair])
                nr = np.concatenate([normals(a) for a in pair])
                frames[fixed].append(grid.render(v, nr).copy())
    for a, b in zip(frames[True], frames[False], strict=True):
        assert np.array_equal(a, b)
