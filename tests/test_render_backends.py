"""Both renderer backends draw the same scene the same way (silhouettes and pixels)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from _render_helpers import RADIUS, silhouette, sphere_texture, sphere_uv
from conftest import require_module

from festvis.render import create_renderer, frame_camera
from festvis.render.scene import Scene

# not importorskip: pyrender must not be imported before EGL is selected
require_module("pyrender", "pyrender", module_level=True)

SIZE = (160, 120)


def bumpy_sphere():
    """An icosphere with a dent and a bulge, so that shading varies over the surface."""
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)
    v = np.asarray(mesh.vertices, dtype=float)
    bump = 1.0 + 0.15 * np.exp(-np.sum((v / RADIUS - [0.5, 0.5, 0.7]) ** 2, axis=1) / 0.05)
    dent = 1.0 - 0.1 * np.exp(-np.sum((v / RADIUS - [-0.4, -0.3, 0.85]) ** 2, axis=1) / 0.05)
    return v * (bump * dent)[:, None], np.asarray(mesh.faces)


@pytest.fixture(scope="module")
def frames():
    v, f = bumpy_sphere()
    out = {}
    for view in ("front", "three-quarter"):
        cam = frame_camera(np.array([v.min(0), v.max(0)]), view, SIZE)
        for shading in ("vertex", "pixel"):
            scene = Scene(faces=f, n_vertices=len(v), camera=cam, size=SIZE, uv=sphere_uv(v),
                          texture=sphere_texture(), background=(1.0, 1.0, 1.0), samples=4,
                          shading=shading)
            for backend in ("moderngl", "pyrender"):
                with create_renderer(scene, backend) as r:
                    r.render(v)
                    out[view, shading, backend] = r.render(v)
    return out


@pytest.mark.parametrize("view", ["front", "three-quarter"])
def test_pixel_shading_reproduces_pyrender(frames, view):
    """moderngl's per-pixel shading is pyrender's shading model: the same frames."""
    a = frames[view, "pixel", "moderngl"].astype(int)
    b = frames[view, "pixel", "pyrender"].astype(int)
    # the same frames, but for rounding: 1 level, on few pixels
    assert np.abs(a - b).max() <= 1 and np.mean(a != b) < 1e-2


@pytest.mark.parametrize("view", ["front", "three-quarter"])
def test_backends_give_matching_frames(frames, view):
    """The default (per-vertex lighting) against pyrender: silhouettes and pixels match."""
    a = frames[view, "vertex", "moderngl"]
    b = frames[view, "vertex", "pyrender"]
    assert a.shape == b.shape == (SIZE[1], SIZE[0], 3)
    sa, sb = silhouette(a, (1, 1, 1)), silhouette(b, (1, 1, 1))
    iou = (sa & sb).sum() / (sa | sb).sum()
    assert iou > 0.98
    both = sa & sb
    diff = np.abs(a.astype(int) - b.astype(int))[both]
    assert diff.mean() < 1.0
    assert np.percentile(diff, 99) <= 8
    # the frames are not trivially equal to something constant: real shading and texture
    assert a[both].std() > 20


def test_backends_differ_when_the_scene_differs(frames):
    """The comparison above can fail: two views of one mesh do not match."""
    a = frames["front", "vertex", "moderngl"]
    b = frames["three-quarter", "vertex", "pyrender"]
    sa, sb = silhouette(a, (1, 1, 1)), silhouette(b, (1, 1, 1))
    both = sa & sb
    assert np.abs(a.astype(int) - b.astype(int))[both].mean() > 5
