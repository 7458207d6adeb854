"""The renderer on a plain textured mesh: cameras, framing, shading, texture orientation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from _render_helpers import RADIUS, silhouette, sphere_texture, sphere_uv

from festvis.errors import UsageError
from festvis.render import Scene, VertexNormals, create_renderer, frame_camera, parse_color
from festvis.render.camera import Camera

SIZE = (160, 120)


@pytest.fixture(scope="module")
def sphere():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces)


def make_scene(sphere, view="front", size=SIZE, **kw) -> Scene:
    v, f = sphere
    cam = frame_camera(np.array([v.min(0), v.max(0)]), view, size)
    return Scene(faces=f, n_vertices=len(v), camera=cam, size=size, uv=sphere_uv(v),
                 texture=sphere_texture(), **kw)


# ---- cameras ------------------------------------------------------------------------------


@pytest.mark.parametrize("view", ["front", "profile", "three-quarter"])
@pytest.mark.parametrize("size", [(160, 120), (120, 160), (200, 200)])
def test_framing_fits_the_box_with_margin(view, size):
    bounds = np.array([[-7.0, -12.0, -9.0], [7.0, 6.0, 3.0]])
    cam = frame_camera(bounds, view, size, margin=0.1)
    corners = np.array([[x, y, z] for x in bounds[:, 0] for y in bounds[:, 1]
                        for z in bounds[:, 2]])
    px = cam.project(corners, size)
    w, h = size
    assert np.all(px[:, 0] >= 0) and np.all(px[:, 0] <= w)
    assert np.all(px[:, 1] >= 0) and np.all(px[:, 1] <= h)
    # tight: on the limiting side a corner reaches the margin (5% of the size each side)
    slack_x = min(px[:, 0].min(), w - px[:, 0].max()) / w
    slack_y = min(px[:, 1].min(), h - px[:, 1].max()) / h
    assert min(slack_x, slack_y) == pytest.approx(0.05, abs=0.01)


def test_view_orientations():
    bounds = np.array([[-5.0, -5.0, -5.0], [5.0, 5.0, 5.0]])
    size = (200, 200)
    front = frame_camera(bounds, "front", size)
    # speaker's left (+x) appears on the image's right; up (+y) at the top
    left, up = front.project(np.array([[4.0, 0, 0], [0, 4.0, 0]]), size)
    assert left[0] > 100 and up[1] < 100
    profile = frame_camera(bounds, "profile", size)
    nose = profile.project(np.array([[0, 0, 4.0]]), size)[0]
    assert nose[0] > 100  # the face looks to the right of a profile image
    tq = frame_camera(bounds, "three-quarter", size)
    nose_tq = tq.project(np.array([[0, 0, 4.0]]), size)[0]
    assert 100 < nose_tq[0] < nose[0]  # turned halfway: the nose is off centre, less so


def test_bad_camera_input():
    with pytest.raises(UsageError, match="unknown view"):
        frame_camera(np.array([[0.0, 0, 0], [1, 1, 1]]), "top")
    with pytest.raises(UsageError):
        frame_camera(np.array([[0, 0, np.nan], [1, 1, 1]]))
    with pytest.raises(UsageError):
        Camera(eye=(0, 0, 0), target=(0, 0, 0)).view_matrix()


# ---- scene and helpers ------------------------------------------------------------------


def test_vertex_normals_of_a_sphere_point_outwards(sphere):
    v, f = sphere
    n = VertexNormals(f, len(v))(v)
    assert n.shape == v.shape and n.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    cos = np.sum(n * v / RADIUS, axis=1)
    assert cos.min() > 0.99


def test_scene_validation(sphere):
    v, f = sphere
    cam = frame_camera(np.array([v.min(0), v.max(0)]))
    with pytest.raises(UsageError, match="faces"):
        Scene(faces=f + len(v), n_vertices=len(v), camera=cam)
    with pytest.raises(UsageError, match="uv"):
        Scene(faces=f, n_vertices=len(v), camera=cam, uv=np.zeros((3, 2)),
              texture=sphere_texture())
    with pytest.raises(UsageError, match="both"):
        Scene(faces=f, n_vertices=len(v), camera=cam, uv=sphere_uv(v))
    with pytest.raises(UsageError, match="size"):
        Scene(faces=f, n_vertices=len(v), camera=cam, size=(0, 10))


@pytest.mark.parametrize(("text", "rgb"), [
    ("white", (1.0, 1.0, 1.0)), ("#ff0000", (1.0, 0.0, 0.0)), ("0,128,255", (0, 128 / 255, 1)),
    ("0.5,0.5,0.5", (0.5, 0.5, 0.5)), ("Black", (0, 0, 0)),
])
def test_parse_color(text, rgb):
    assert parse_color(text) == pytest.approx(rgb)


@pytest.mark.parametrize("text", ["nocolour", "1,2", "300,0,0", "#12"])
def test_parse_color_errors(text):
    with pytest.raises(UsageError):
        parse_color(text)


# ---- the default backend -----------------------------------------------------------------


def test_moderngl_frame_content(sphere):
    v, _ = sphere
    bg = (0.2, 0.2, 0.2)
    scene = make_scene(sphere, background=bg)
    with create_renderer(scene, "moderngl") as r:
        frame = r.render(v)
    h, w = SIZE[1], SIZE[0]
    assert frame.shape == (h, w, 3) and frame.dtype == np.uint8
    # the background is exactly the background colour where the sphere is not
    for corner in (frame[0, 0], frame[0, -1], frame[-1, 0], frame[-1, -1]):
        assert tuple(corner) == (51, 51, 51)
    # the silhouette is the projected disk of the sphere
    mask = silhouette(frame, bg)
    cam = scene.camera
    centre = cam.project(np.zeros((1, 3)), SIZE)[0]
    edge = cam.project(np.array([[0.0, RADIUS, 0.0]]), SIZE)[0]
    dist = np.linalg.norm(np.asarray(cam.eye))
    # apparent radius of a sphere seen from distance d: d * tan(asin(R / d)) at the centre
    radius_px = abs(centre[1] - edge[1]) * (dist / np.sqrt(dist**2 - RADIUS**2))
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    disk = (xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 <= radius_px**2
    iou = (mask & disk).sum() / (mask | disk).sum()
    assert iou > 0.95
    # texture orientation: red above, blue below, the green band (+x) on the image's right
    cy, cx = int(centre[1]), int(centre[0])
    top, bottom = frame[cy - 15, cx].astype(int), frame[cy + 15, cx].astype(int)
    assert top[0] > top[2] + 50 and bottom[2] > bottom[0] + 50
    green = (frame[:, :, 1].astype(int) - frame[:, :, 0] > 60) & mask
    cols = np.nonzero(green.any(axis=0))[0]
    assert cols.size and cols.min() > cx
    # lit from the upper left of the camera: upper-left quadrant brighter than lower-right
    lum = frame.astype(float).mean(axis=2)
    ul = lum[cy - 20:cy - 5, cx - 20:cx - 5].mean()
    lr = lum[cy + 5:cy + 20, cx + 5:cx + 20].mean()
    assert ul > lr


def test_moderngl_is_deterministic_and_follows_the_vertices(sphere):
    v, _ = sphere
    scene = make_scene(sphere, background=(1, 1, 1))
    with create_renderer(scene) as r:
        a = r.render(v)
        b = r.render(v)
        moved = r.render(v + np.array([3.0, 0.0, 0.0]))
    assert np.array_equal(a, b)
    ma, mm = silhouette(a, (1, 1, 1)), silhouette(moved, (1, 1, 1))
    xa = np.nonzero(ma.any(axis=0))[0].mean()
    xm = np.nonzero(mm.any(axis=0))[0].mean()
    assert xm > xa + 5  # +x is the image's right in the frontal view


def test_antialiasing_approaches_a_supersampled_reference(sphere):
    v, _ = sphere
    big = (SIZE[0] * 4, SIZE[1] * 4)
    with create_renderer(make_scene(sphere, size=big, samples=1)) as r:
        ref = r.render(v).astype(float)
    ref = ref.reshape(SIZE[1], 4, SIZE[0], 4, 3).mean(axis=(1, 3))
    # edge pixels: partly covered in the reference (neither pure background nor surface)
    with create_renderer(make_scene(sphere, size=big, samples=1, background=(0, 0, 0))) as r:
        black = r.render(v).astype(float)
    with create_renderer(make_scene(sphere, size=big, samples=1, background=(1, 1, 1))) as r:
        white = r.render(v).astype(float)
    covered = (np.abs(black - white).max(axis=2) < 1).reshape(SIZE[1], 4, SIZE[0], 4)
    frac = covered.mean(axis=(1, 3))
    edge = (frac > 0.1) & (frac < 0.9)
    assert edge.sum() > 50
    errors = {}
    for name, kw in {"none": {"samples": 1}, "msaa": {"samples": 4},
                     "fxaa": {"samples": 1, "fxaa": True}}.items():
        with create_renderer(make_scene(sphere, **kw)) as r:
            frame = r.render(v).astype(float)
        errors[name] = np.abs(frame - ref)[edge].mean()
        # away from the edges anti-aliasing changes (almost) nothing
        inner = (frac == 1.0)
        assert np.abs(frame - ref)[inner].mean() < 3.0
    assert errors["msaa"] < 0.6 * errors["none"]
    assert errors["fxaa"] < 0.65 * errors["none"]


def test_two_renderers_side_by_side(sphere):
    """Interleaved calls on two live renderers give each its own frames."""
    v, _ = sphere
    front, profile = make_scene(sphere), make_scene(sphere, view="profile")
    with create_renderer(front) as a:
        alone_front = a.render(v)
    with create_renderer(profile) as b:
        alone_profile = b.render(v)
    with create_renderer(front) as a, create_renderer(profile) as b:
        for _ in range(2):
            assert np.array_equal(a.render(v), alone_front)
            assert np.array_equal(b.render(v), alone_profile)


def test_profile_view_shows_the_side(sphere):
    v, _ = sphere
    scene = make_scene(sphere, view="profile", background=(1, 1, 1))
    with create_renderer(scene) as r:
        frame = r.render(v)
    # from the speaker's right (-x) the green band on +x is hidden
    green = (frame[:, :, 1].astype(int) - frame[:, :, 0] > 60) & silhouette(frame, (1, 1, 1))
    assert green.sum() == 0


def test_render_rejects_wrong_vertices(sphere):
    scene = make_scene(sphere)
    with create_renderer(scene) as r, pytest.raises(UsageError, match="vertices"):
        r.render(np.zeros((3, 3)))


def test_unknown_backend(sphere):
    with pytest.raises(UsageError, match="unknown renderer backend"):
        create_renderer(make_scene(sphere), "povray")


def test_linear_mesh_normals_equal_the_vertex_normals(sphere):
    """The quadratic-form normals of a linear mesh are exactly the recomputed normals."""
    from festvis.render import LinearMeshNormals

    v, f = sphere
    rng = np.random.default_rng(7)
    basis = rng.normal(scale=0.3, size=(6, *v.shape))
    linear = LinearMeshNormals(f, v, basis)
    direct = VertexNormals(f, len(v))
    for _ in range(3):
        alpha = rng.normal(size=6)
        verts = v + np.tensordot(alpha, basis, axes=(0, 0))
        np.testing.assert_allclose(linear(alpha), direct(verts), atol=1e-4)
    with pytest.raises(UsageError):
        linear(np.zeros(5))


def test_linear_mesh_normals_skip_parameters_at_zero(sphere):
    """Parameters at exactly 0 (a neutral tongue, the lids between blinks) leave their
    pairs out of the product: the normals stay those of the vertices, whichever set is
    at 0 from one frame to the next, and a pickled copy (a render helper's) keeps no
    rows of the set last used."""
    import pickle

    from festvis.render import LinearMeshNormals

    v, f = sphere
    rng = np.random.default_rng(8)
    basis = rng.normal(scale=0.3, size=(6, *v.shape))
    linear = LinearMeshNormals(f, v, basis)
    direct = VertexNormals(f, len(v))
    for zero in ([4, 5], [0, 2, 3], [4, 5], [], [5]):
        alpha = rng.normal(size=6)
        alpha[zero] = 0.0
        verts = v + np.tensordot(alpha, basis, axes=(0, 0))
        np.testing.assert_allclose(linear(alpha), direct(verts), atol=1e-4)
    used = linear._used[1]
    assert used is not None and len(used) == 21  # (1, alpha) without the 6th: 6 * 7 / 2
    copy = pickle.loads(pickle.dumps(linear))
    assert copy._used[1] is None
    np.testing.assert_array_equal(copy(alpha), linear(alpha))


def test_front_to_back_orders_the_triangles_nearest_first(sphere):
    from festvis.render.scene import front_to_back

    v, f = sphere
    eye = (0.0, 0.0, 50.0)
    ordered = front_to_back(f, v, eye)
    assert sorted(map(tuple, ordered)) == sorted(map(tuple, f))  # the same triangles
    distance = np.linalg.norm(v[ordered].mean(axis=1) - eye, axis=1)
    assert (np.diff(distance) >= 0).all()
    assert not np.array_equal(ordered, f)


@pytest.mark.parametrize("pixel_format", ["rgb24", "yuv420p"])
def test_fxaa_leaves_no_trace_of_earlier_frames(sphere, pixel_format):
    """FXAA writes the frame only in the boxes around the mesh, of this frame and the one
    before, and the yuv420p pass converts only those: a moving mesh leaves nothing
    behind, every frame is that of a fresh renderer."""
    v, _ = sphere
    scene = make_scene(sphere, samples=1, fxaa=True, background=(0.2, 0.4, 0.6),
                       pixel_format=pixel_format)
    path = [v + np.array([4.0, 2.0, 0.0]), v * 0.5, v + np.array([0.0, -5.0, 1.0]), v]
    with create_renderer(scene) as r:
        frames = [r.render(p) for p in path]
    for p, frame in zip(path, frames, strict=True):
        with create_renderer(scene) as r:
            assert np.array_equal(r.render(p), frame)
    assert not np.array_equal(frames[0], frames[1])
    scene = replace(scene, pixel_format="rgb24")
    with create_renderer(scene) as r:
        fresh = r.render(v)
    bg = np.array([51, 102, 153])
    assert (np.abs(fresh[0].astype(int) - bg).max(axis=1) <= 1).all()  # top row: background
