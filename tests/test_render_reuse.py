"""What one render call leaves for the next: framing bounds per model, textures per context.

Both are caches, so the tests check what a cache can get wrong: a stale value after
the input changed, a value shared where callers could corrupt it, and frames that
differ from those of a renderer made from scratch.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh
from _render_helpers import RADIUS, sphere_texture, sphere_uv

from festvis.model import load_model
from festvis.render import create_renderer, frame_camera, framing_bounds, model_bounds
from festvis.render import moderngl_backend as mgl
from festvis.render.scene import Scene

SIZE = (96, 72)


def direct_bounds(model) -> np.ndarray:
    """The head box computed from scratch, without any cache: every render vertex no lower
    than 3 cm under the chin at rest (the shoulders are left out), at every viseme."""
    alphas = np.vstack([np.zeros((1, 6)), model.viseme_alpha])
    chin = model.points(np.zeros(6))[model.landmarks["menton"], 1]
    head = model.render_vertices(np.zeros(6))[:, 1] >= chin - 3.0
    assert 0 < head.sum() < model.n_vertices  # the bundled head has shoulders to leave out
    v = model.render_vertices(alphas)[:, head].reshape(-1, 3)
    return np.array([v.min(axis=0), v.max(axis=0)])


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_bounds_are_kept_per_model_and_follow_a_changed_model(model):
    first = model_bounds(model)
    np.testing.assert_array_equal(first, direct_bounds(model))
    first[:] = 0.0  # the caller's copy: the cache must not see this
    np.testing.assert_array_equal(model_bounds(model), direct_bounds(model))
    np.testing.assert_array_equal(framing_bounds(model, "head"), direct_bounds(model))
    # a changed model (a new object) gets its own box: jaw opened much wider
    alpha = model.viseme_alpha.copy()
    alpha[:, 0] *= 3.0
    wide = dataclasses.replace(model, viseme_alpha=alpha)
    assert not np.array_equal(model_bounds(wide), model_bounds(model))
    np.testing.assert_array_equal(model_bounds(wide), direct_bounds(wide))


def test_bounds_follow_viseme_parameters_edited_in_place(model):
    own = dataclasses.replace(model, viseme_alpha=model.viseme_alpha.copy())
    mouth = framing_bounds(own, "mouth")
    before = model_bounds(own)
    own.viseme_alpha[:, 0] *= 3.0
    assert not np.array_equal(model_bounds(own), before)
    np.testing.assert_array_equal(model_bounds(own), direct_bounds(own))
    assert not np.array_equal(framing_bounds(own, "mouth"), mouth)


def sphere_scene(texture: np.ndarray) -> Scene:
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)
    v = np.asarray(mesh.vertices, dtype=float)
    cam = frame_camera(np.array([v.min(0), v.max(0)]), "front", SIZE)
    return Scene(faces=np.asarray(mesh.faces), n_vertices=len(v), camera=cam, size=SIZE,
                 uv=sphere_uv(v), texture=texture, samples=1, fxaa=True)


def test_renderers_share_one_texture_per_image_and_give_the_same_frames():
    scene = sphere_scene(sphere_texture())
    v = np.asarray(trimesh.creation.icosphere(subdivisions=3, radius=RADIUS).vertices)
    with create_renderer(scene, "moderngl") as a:
        frame_a = a.render(v)
        with create_renderer(scene, "moderngl") as b:
            assert b._texture is a._texture  # uploaded (and mipmapped) once
            np.testing.assert_array_equal(b.render(v), frame_a)
    with create_renderer(scene, "moderngl") as c:  # the texture outlives its renderers
        np.testing.assert_array_equal(c.render(v), frame_a)
    # an image with other content (same size, same array shape) is another texture
    other = sphere_texture()
    other[:32] = (240, 240, 40)
    with create_renderer(sphere_scene(other), "moderngl") as d, \
            create_renderer(scene, "moderngl") as e:
        assert d._texture is not e._texture
        frame_d = d.render(v)
        assert np.abs(frame_d.astype(int) - frame_a).max() > 100  # yellow, not red
        np.testing.assert_array_equal(e.render(v), frame_a)  # interleaved: no cross-talk


def test_unused_textures_are_released_beyond_the_kept_few():
    v = np.asarray(trimesh.creation.icosphere(subdivisions=3, radius=RADIUS).vertices)
    n = mgl._TextureCache.keep + 3
    for k in range(n):
        tex = sphere_texture()
        tex[0, 0] = (k, 0, 0)  # n distinct images
        with create_renderer(sphere_scene(tex), "moderngl") as r:
            r.render(v)
    _ctx, cache = mgl.shared_context()
    assert len(cache._entries) <= mgl._TextureCache.keep
    assert all(users == 0 for _, users in cache._entries.values())


def test_a_forgotten_context_is_replaced():
    """After the display is terminated (pyrender's delete) a new context is made."""
    scene = sphere_scene(sphere_texture())
    v = np.asarray(trimesh.creation.icosphere(subdivisions=3, radius=RADIUS).vertices)
    with create_renderer(scene, "moderngl") as r:
        frame = r.render(v)
    old, _ = mgl.shared_context()
    mgl.forget_shared_context()
    new, _ = mgl.shared_context()
    assert new is not old
    with create_renderer(scene, "moderngl") as r:
        np.testing.assert_array_equal(r.render(v), frame)
