"""The pyrender backend (optional extra ``festvis[pyrender]``: pyrender 0.1.45, PyOpenGL 3.1.0).

pyrender is the design card's original choice. It re-uploads the mesh every frame (a
pyrender mesh is immutable once it is on the GPU), so it is slower than the moderngl
backend; it is kept as an independent second implementation that the tests compare
the default against.

pyrender always lights per pixel and multisamples 4x: ``Scene.shading`` and
``Scene.samples`` do not apply to it.

All workarounds that pyrender 0.1.45 and PyOpenGL 3.1.0 need live in
:func:`import_pyrender`, and nowhere else.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from ..errors import ToolError
from .base import BaseRenderer
from .scene import Scene, srgb_to_linear


def _opengl_uses_egl() -> bool:
    try:
        import OpenGL.platform

        return type(OpenGL.platform.PLATFORM).__name__ == "EGLPlatform"
    except Exception:
        return False


def import_pyrender():
    """Import pyrender headless, with the workarounds it needs; return the module.

    Workarounds, all of them here:

    * PyOpenGL picks its platform when first imported: ``PYOPENGL_PLATFORM=egl`` must
      be set before that, or it looks for an X display (GLX). If OpenGL was already
      imported with another platform we cannot fix it and say so.
    * pyrender 0.1.45 uses ``np.infty``, removed in NumPy 2.0 (mesh bounds): alias it
      to ``np.inf``.
    * PyOpenGL 3.1.0 under EGL resolves GL entry points through the EGL library, which
      fails on some drivers for ``glGetError`` at import; its ``OpenGL.ERROR_CHECKING``
      checks also call ``glGetError`` after every GL call, which is slow and reports
      spurious errors under EGL without a current surface: turn them off.

    Raises
    ------
    ToolError
        If pyrender or PyOpenGL is not installed, or OpenGL was imported without EGL.
    """
    if "OpenGL" not in sys.modules:
        os.environ["PYOPENGL_PLATFORM"] = "egl"
    elif not _opengl_uses_egl():
        raise ToolError("PyOpenGL was imported before festvis could select its headless EGL "
                        "platform; set PYOPENGL_PLATFORM=egl in the environment")
    if not hasattr(np, "infty"):
        np.infty = np.inf  # type: ignore[attr-defined]
    try:
        import pyrender
    except ImportError as exc:
        raise ToolError(f"the pyrender backend needs the extra festvis[pyrender] ({exc})") \
            from None
    return pyrender


class PyrenderRenderer(BaseRenderer):
    """Render a :class:`Scene` with pyrender's OffscreenRenderer (always 4x multisampled)."""

    name = "pyrender"

    def __init__(self, scene: Scene) -> None:
        super().__init__(scene)
        pyrender = self._pr = import_pyrender()
        width, height = scene.size
        try:
            self._renderer = pyrender.OffscreenRenderer(width, height)
        except Exception as exc:
            raise ToolError(f"pyrender cannot create an EGL context ({exc})") from None
        self._scene = pyrender.Scene(bg_color=[*scene.background, 1.0],
                                     ambient_light=[scene.ambient] * 3)
        cam = scene.camera
        self._scene.add(pyrender.PerspectiveCamera(
            yfov=np.radians(cam.fov_y), aspectRatio=scene.aspect, znear=cam.near, zfar=cam.far),
            pose=cam.pose())
        for direction, radiance in scene.world_lights():
            intensity = float(radiance.max()) or 1.0
            # a pyrender directional light shines along its node's -z axis
            z = -direction
            helper = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0, 0])
            x = np.cross(helper, z)
            x /= np.linalg.norm(x)
            pose = np.eye(4)
            pose[:3, 0], pose[:3, 1], pose[:3, 2] = x, np.cross(z, x), z
            self._scene.add(pyrender.DirectionalLight(color=radiance / intensity,
                                                      intensity=intensity), pose=pose)
        texture = None
        if scene.texture is not None:
            from pyrender.constants import GLTF

            sampler = pyrender.Sampler(magFilter=GLTF.LINEAR, minFilter=GLTF.LINEAR_MIPMAP_LINEAR,
                                       wrapS=GLTF.CLAMP_TO_EDGE, wrapT=GLTF.CLAMP_TO_EDGE)
            texture = pyrender.Texture(source=scene.texture, source_channels="RGB",
                                       sampler=sampler)
        self._material = pyrender.MetallicRoughnessMaterial(
            baseColorFactor=[*srgb_to_linear(scene.base_color), 1.0], metallicFactor=0.0,
            roughnessFactor=float(scene.roughness), baseColorTexture=texture,
            doubleSided=bool(scene.double_sided))
        self._node = None

    def _render(self, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
        pyrender = self._pr
        scene = self.scene
        primitive = pyrender.Primitive(
            positions=vertices, normals=normals, indices=scene.faces,
            texcoord_0=scene.uv, material=self._material)
        if self._node is not None:
            self._scene.remove_node(self._node)
        self._node = self._scene.add(pyrender.Mesh([primitive]))
        color, _depth = self._renderer.render(self._scene)
        return np.ascontiguousarray(color[:, :, :3], dtype=np.uint8)

    def _release(self) -> None:
        renderer = getattr(self, "_renderer", None)
        if renderer is not None:
            renderer.delete()
            self._renderer = None
            # delete() terminates the EGL display, and with it the context the moderngl
            # renderers share: they must make a new one
            from .moderngl_backend import forget_shared_context

            forget_shared_context()
