"""``festvis compare``'s video in one pass, and the plots drawn beside it.

The grid of heads is drawn into one framebuffer (one upload, one FXAA pass, one
read-back per frame: :class:`festvis.render.moderngl_backend.GridRenderer`); these
tests hold it to what a renderer per model, composited, gives. Measured on the bundled
head, four random corpus visemes: whole head (the default framing) at 160x120 and
640x480, at most 1 level of 255 in 0.03 % of the pixels (a vertex whose window
coordinate rounds differently once the viewport moves it); mouth close-up, where the
mesh fills the cell, up to 74 levels on about 1 % of the pixels, all within 3 px of a
cell's border (FXAA there sees the gutter between the cells, a single renderer its
frame's edge repeated), and within 1 level elsewhere.
"""

from __future__ import annotations

import numpy as np
import pytest

from festvis.compare.beside import Beside
from festvis.errors import InputError
from festvis.model import load_model


@pytest.fixture(scope="module")
def head():
    return load_model()


def _poses(head, n, seed=1):
    rng = np.random.default_rng(seed)
    visemes = np.asarray(head.viseme_alpha, dtype=float)
    return visemes[rng.integers(0, len(visemes), n)]


def _single(scene, head, poses):
    from festvis.render.animate import mesh_normals
    from festvis.render.moderngl_backend import ModernGLRenderer

    normals = mesh_normals(head)
    with ModernGLRenderer(scene) as r:
        return [r.render(head.render_vertices(a[None])[0], normals(a)) for a in poses]


def _grid(scene, head, poses, cols=2):
    from festvis.render.animate import mesh_normals
    from festvis.render.moderngl_backend import GridRenderer

    normals = mesh_normals(head)
    with GridRenderer(scene, len(poses), cols) as g:
        cells = g.render_cells([head.render_vertices(a[None])[0] for a in poses],
                               [normals(a) for a in poses])
        return [c.copy() for c in cells]


def _border(shape, width):
    h, w = shape
    yy, xx = np.mgrid[:h, :w]
    return np.minimum.reduce([yy, xx, h - 1 - yy, w - 1 - xx]) < width


@pytest.mark.parametrize("size", [(160, 120), (320, 240)])
def test_one_pass_grid_cells_are_the_single_renderers_frames(head, size):
    from festvis.compare.video import head_scene

    scene = head_scene(head, size)
    poses = _poses(head, 4)
    for cell, single in zip(_grid(scene, head, poses), _single(scene, head, poses),
                            strict=True):
        assert cell.shape == single.shape == (size[1], size[0], 3)
        diff = np.abs(cell.astype(int) - single.astype(int)).max(axis=2)
        assert diff.max() <= 2
        assert (diff > 0).mean() < 0.002
        assert (single != single[0, 0]).any(axis=2).mean() > 0.1  # a head, not a blank


def test_mouth_close_up_differs_only_at_the_cell_borders(head):
    from festvis.compare.video import head_scene

    scene = head_scene(head, (160, 120), framing="mouth")
    poses = _poses(head, 3)
    for cell, single in zip(_grid(scene, head, poses, cols=3), _single(scene, head, poses),
                            strict=True):
        diff = np.abs(cell.astype(int) - single.astype(int)).max(axis=2)
        assert diff[~_border(diff.shape, 4)].max() <= 2
        assert (diff > 2).mean() < 0.03


def test_grid_frames_equal_the_composite_of_per_model_renders(head):
    """The video's frames (labels, footer, cells) against per-model renders + compose."""
    from festvis.compare.grid import compose, layout
    from festvis.compare.video import grid_cells, head_scene

    scene = head_scene(head, (96, 72))
    labels = ["a", "b", "c", "d", "e"]  # five: a 3 x 2 grid with an empty cell
    rng = np.random.default_rng(7)
    alphas = [_poses(head, 6, seed=s) for s in range(4)] + [rng.normal(0, 0.5, (3, 6))]
    alphas[2] = alphas[1].copy()  # two models that agree: one drawing for both
    alphas[3][2:4] = alphas[3][1]  # a pose held for three frames: drawn once
    grid = layout(len(labels), (96, 72))
    frames = [compose(c, labels, grid, "a:")
              for c in grid_cells(head, scene, alphas, 6, cols=grid.cols)]
    assert len(frames) == 6
    for k, frame in enumerate(frames):
        # a trajectory shorter than the video holds its last pose
        poses = [a[min(k, len(a) - 1)] for a in alphas]
        expected = compose(_single(scene, head, poses), labels, grid, "a:")
        assert frame.shape == expected.shape == (grid.size[1], grid.size[0], 3)
        diff = np.abs(frame.astype(int) - expected.astype(int))
        assert diff.max() <= 2 and (diff.max(axis=2) > 0).mean() < 0.002


def test_cells_drawn_are_only_the_changed_ones(head):
    from festvis.compare.video import head_scene
    from festvis.render.animate import mesh_normals
    from festvis.render.moderngl_backend import GridRenderer

    scene = head_scene(head, (64, 48))
    normals = mesh_normals(head)
    a, b = _poses(head, 2)
    cells = [(head.render_vertices(x[None])[0], normals(x)) for x in (a, b, a)]
    with GridRenderer(scene, 3, 3) as g:
        first = [c.copy() for c in g.render_cells(*zip(*cells, strict=True))]
        assert g._to_draw == [0, 1]  # the third cell shows the first's picture
        again = [c.copy() for c in g.render_cells(*zip(*cells, strict=True))]
        assert g._to_draw == []  # nothing changed: nothing drawn
        swapped = [c.copy() for c in g.render_cells(*zip(cells[1], cells[0], cells[2],
                                                              strict=True))]
        assert g._to_draw == [0, 1]  # b, a drawn; the third is the second's twin
        whole = g.render(np.concatenate([c[0] for c in cells]),
                         np.concatenate([c[1] for c in cells])).copy()
        assert g._to_draw == [0, 1, 2]  # render() itself draws every cell
        assert g.render_cells(*zip(*cells, strict=True)) and g._to_draw == [0, 1]  # forgot all
    assert whole.shape == (48, 3 * 64 + 2 * 8, 3)
    for j, picture in enumerate(first):
        cell = whole[:, j * 72:j * 72 + 64].astype(int)
        assert np.abs(cell - picture.astype(int)).max() <= 2
    def close(x, y):  # the same pose drawn in another cell: within a level or two
        return np.abs(x.astype(int) - y.astype(int)).max() <= 2

    assert np.array_equal(first[0], first[2]) and not close(first[0], first[1])
    assert all(np.array_equal(x, y) for x, y in zip(first, again, strict=True))
    assert close(swapped[0], first[1]) and close(swapped[1], first[0])
    assert np.array_equal(swapped[2], swapped[1])


def test_cells_redrawn_in_place_are_the_single_renderers_frames(head):
    """Poses changing in some cells only (the others kept, or copied from a twin)."""
    from festvis.compare.video import head_scene
    from festvis.render.animate import mesh_normals
    from festvis.render.moderngl_backend import GridRenderer

    scene = head_scene(head, (96, 72))
    normals = mesh_normals(head)
    p = _poses(head, 5, seed=3)
    frames = [[p[0], p[1], p[2], p[3], p[4]], [p[0], p[3], p[2], p[3], p[4]],
              [p[4], p[3], p[4], p[3], p[4]], [p[1], p[1], p[1], p[1], p[1]],
              [p[2], p[1], p[0], p[1], p[2]]]
    with GridRenderer(scene, 5, 3) as g:  # a 3 x 2 grid with an empty cell
        for poses in frames:
            cells = g.render_cells([head.render_vertices(a[None])[0] for a in poses],
                                   [normals(a) for a in poses])
            for cell, single in zip(cells, _single(scene, head, poses), strict=True):
                assert np.abs(cell.astype(int) - single.astype(int)).max() <= 2


@pytest.mark.parametrize("samples", [1, 4])
def test_grid_fxaa_in_band_boxes_equals_fxaa_over_each_whole_cell(head, monkeypatch, samples):
    """FXAA only in each drawn cell's band boxes gives the very pixels of FXAA over the
    cell's whole rectangle, also for cells kept from an earlier frame, at the head's own
    640x480: with the draw writing FXAA's output too (no multisampling), and without
    (multisampling: the cell's output region is cleared to the background first)."""
    import dataclasses

    from festvis.compare.video import head_scene
    from festvis.render import moderngl_backend
    from festvis.render.animate import mesh_normals

    scene = dataclasses.replace(head_scene(head, (640, 480)), samples=samples)
    normals = mesh_normals(head)
    p = _poses(head, 4, seed=5)
    frames = [[p[0], p[1], p[2], p[3]], [p[0], p[3], p[2], p[1]], [p[1], p[3], p[1], p[1]]]
    # the head moved well aside in a cell (its old picture lies outside the new bands)
    moved = [(0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0)], [(0, 0, 0)] * 4, \
        [(6.0, -4.0, 0.0), (0, 0, 0), (-5.0, 3.0, 0.0), (0, 0, 0)]

    def run():
        out = []
        with moderngl_backend.GridRenderer(scene, 4, 2) as g:
            assert g._copy_out == (samples == 1)
            for poses, shifts in zip(frames, moved, strict=True):
                cells = g.render_cells([head.render_vertices(a[None])[0] + np.asarray(d)
                                        for a, d in zip(poses, shifts, strict=True)],
                                       [normals(a) for a in poses])
                out.append([c.copy() for c in cells])
        return out

    banded = run()
    calls = []

    def whole_cell(self, vertices, size=None, faces_by_corner=None):
        calls.append(size)
        return None  # no bands: the fallback, one rectangle around the cell's mesh

    monkeypatch.setattr(moderngl_backend.GridRenderer, "_fxaa_boxes", whole_cell)
    whole = run()
    assert calls and all(size == (640, 480) for size in calls)
    for a, b in zip(banded, whole, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)


def test_grid_renderer_checks_its_input(head):
    from festvis.compare.video import head_scene
    from festvis.render.moderngl_backend import GridRenderer

    scene = head_scene(head, (64, 48))
    with pytest.raises(ValueError, match="at least one cell"):
        GridRenderer(scene, 0, 2)
    with GridRenderer(scene, 2, 2) as g:
        assert g.scene.size == (64 * 2 + 8, 48)
        v = head.render_vertices(np.zeros((1, 6)))[0]
        with pytest.raises(ValueError, match="expected 2 vertex"):
            g.render_cells([v], [v])


# ------------------------------------------------------------------ the job beside the video


def _square(x):
    return x * x


def _fail(path):
    raise InputError("not a plot", file=path, line=3)


def _print_and_return():
    print("chatter on standard output")
    return "result"


def _job(fn, *args, enabled=True, preload=()):
    job = Beside(enabled=enabled, preload=preload)
    job.submit(fn, *args)
    return job


def test_beside_returns_the_result_of_the_other_process():
    with _job(_square, 7, preload=["json", "no_such_module_here"]) as job:
        assert job.wait() == 49
    with _job(_print_and_return) as job:  # the job's prints do not spoil the reply
        assert job.wait() == "result"
    with _job(_square, 3, enabled=False) as job:  # run here, when waited for
        assert job._child is None and job.wait() == 9
    with Beside() as job, pytest.raises(RuntimeError, match="no job"):
        job.wait()


def test_beside_raises_the_jobs_error_here_as_it_was():
    with _job(_fail, "x.csv") as job, pytest.raises(InputError) as info:
        job.wait()
    assert str(info.value) == "x.csv:3: not a plot"
    assert info.value.file == "x.csv" and info.value.line == 3


def test_an_error_here_ends_the_job():
    import time

    with pytest.raises(RuntimeError, match="video failed"), _job(time.sleep, 60) as job:
        raise RuntimeError("video failed")
    assert job._child.poll() is not None  # killed, not left running for a minute
    with Beside() as idle:  # started, never given a job: ended on leaving the block
        pass
    assert idle._child.poll() is not None


def _echo_twice(prefix):
    from festvis.compare.beside import receive

    first = receive()
    second = receive()
    try:
        receive()
    except EOFError:
        return [prefix, first, second, "end"]
    return [prefix, first, second, "more?"]


def _setup_then_wait():
    from festvis.compare.beside import receive

    try:
        receive()
    except EOFError:  # the parent stopped before sending
        return "stopped"
    return "got it"


def test_beside_job_gets_more_input_later():
    with Beside() as job:
        job.submit(_echo_twice, "p", more=True)
        job.send({"a": np.arange(3)}, last=False)
        job.send("two")
        with pytest.raises(RuntimeError, match="more input"):
            job.send("three")  # the last was sent
        prefix, first, second, end = job.wait()
    assert (prefix, second, end) == ("p", "two", "end")
    assert np.array_equal(first["a"], np.arange(3))
    with Beside(enabled=False) as here, pytest.raises(RuntimeError, match="second process"):
        here.submit(_echo_twice, "p", more=True)
    with Beside() as plain:
        plain.submit(_square, 2)
        with pytest.raises(RuntimeError, match="more input"):
            plain.send(1)  # submitted without more=True: its input is closed
        assert plain.wait() == 4


def test_an_error_here_ends_a_job_waiting_for_input():
    with pytest.raises(RuntimeError, match="curves failed"), Beside() as job:
        job.submit(_setup_then_wait, more=True)
        raise RuntimeError("curves failed")
    assert job._child.poll() is not None


def _report_files(out):
    return {p.relative_to(out).as_posix(): p.read_bytes()
            for p in sorted(out.rglob("*")) if p.is_file()}


def _decoded(path):
    import imageio.v2 as imageio

    with imageio.get_reader(path, "ffmpeg") as reader:
        return np.stack([f for f in reader])


def test_video_process_report_is_the_in_process_report(realdata, tmp_path):
    """``festvis compare`` renders the video in a second process from curves computed
    first (:class:`festvis.compare.video.VideoProcess`) and draws the plots meanwhile; the
    report is the one :func:`write_report` writes in one process (plots beside), file for
    file, and the video the same frames."""
    import shutil

    from festvis.api import read
    from festvis.cli import main
    from festvis.compare.comparison import compare
    from festvis.compare.models import parse_models
    from festvis.compare.report import write_report

    pho = tmp_path / "w5.pho"
    shutil.copy(realdata / "pho" / "mbrolav_de1_w5.pho", pho)
    models = "spline,linear,pchip"
    out = tmp_path / "cli"
    assert main(["-q", "compare", str(pho), "--coarticulation", models, "--size", "96x72",
                 "--fps", "12.5", "-o", str(out)]) == 0
    head = load_model()
    utt = read(str(pho))
    comp = compare(utt, head, parse_models(models), fps=12.5)
    lib = write_report(comp, tmp_path / "lib", cell=(96, 72), quiet=True)
    a, b = _report_files(out), _report_files(lib)
    assert a.keys() == b.keys() and "compare.mp4" in a
    for name in a:
        if name != "compare.mp4":
            assert a[name].replace(bytes(out), bytes(tmp_path / "lib")) == b[name], name
    va, vb = _decoded(out / "compare.mp4"), _decoded(lib / "compare.mp4")
    assert va.shape == vb.shape and len(va) == round(comp.utterance.duration * 12.5)
    assert np.array_equal(va, vb)


def test_video_process_error_is_raised_here_and_a_failure_here_ends_it(tmp_path):
    from festvis.compare.video import VideoProcess
    from festvis.errors import UsageError
    from festvis.segments import Segment

    head = load_model()
    alphas = [_poses(head, 3), _poses(head, 3, seed=2)]
    segments = [Segment(label="a", start=0.0, end=0.12, phone="a")]
    with VideoProcess(None, 2, cell=(64, 48), backend="nosuch") as video:
        video.start(tmp_path / "v.mp4", ["x", "y"], alphas, segments, fps=25, quiet=True)
        with pytest.raises(UsageError, match="nosuch"):
            video.finish()
    assert not (tmp_path / "v.mp4").exists()
    with pytest.raises(RuntimeError, match="curves failed"), \
            VideoProcess(None, 2, cell=(64, 48)) as video:
        raise RuntimeError("curves failed")
    assert video._beside._child.poll() is not None
    with VideoProcess(None, 2, cell=(64, 48)) as video:
        video.start(tmp_path / "v.mp4", ["x", "y"], alphas, segments, fps=25, quiet=True)
        assert video.finish() == []
    frames = _decoded(tmp_path / "v.mp4")
    assert frames.shape[0] == 3


def test_yuv_grid_is_the_rgb_grid_converted(head):
    """The grid in yuv420p (converted on the GPU, put together from the cells' planes)
    against the RGB grid converted in NumPy: the same within a level, almost everywhere
    exactly (the GPU pass's rounding); the composition alone is exact."""
    from festvis.compare.grid import compose, compose_yuv420p, layout, yuv_layout_ok
    from festvis.compare.video import GridDrawer, head_scene
    from festvis.render.yuv import rgb_to_yuv420p, yuv420p_planes

    labels = ["a", "b", "c"]
    grid = layout(3, (96, 72))
    assert yuv_layout_ok(grid) and not yuv_layout_ok(layout(3, (96, 300)))  # label 25 px
    scene = head_scene(head, (96, 72))
    alphas = [_poses(head, 4, seed=s) for s in range(3)]
    with GridDrawer(head, scene, 3, cols=grid.cols) as rgb, \
            GridDrawer(head, scene, 3, cols=grid.cols, yuv=True) as yuv:
        assert (rgb.pixel_format, yuv.pixel_format) == ("rgb24", "yuv420p")
        for k, (a, b) in enumerate(zip(rgb.cells(alphas, 4), yuv.cells(alphas, 4),
                                       strict=True)):
            frame = compose(a, labels, grid, f"p{k}")
            expected = rgb_to_yuv420p(frame)
            planes = [yuv420p_planes(rgb_to_yuv420p(c), (96, 72)) for c in a]
            assert np.array_equal(compose_yuv420p(planes, labels, grid, f"p{k}"), expected)
            got = compose_yuv420p(b, labels, grid, f"p{k}")
            diff = np.abs(got.astype(int) - expected.astype(int))
            assert got.shape == expected.shape and diff.max() <= 1 and (diff > 0).mean() < 1e-3
    with pytest.raises(ValueError, match="even"):
        compose_yuv420p(planes, labels, layout(3, (96, 300)))
    odd = head_scene(head, (98, 72))  # 3 x 98 + 16 = 310 px: not a multiple of 4
    with GridDrawer(head, odd, 3, cols=3, yuv=True) as drawer:
        assert drawer.pixel_format == "rgb24"
