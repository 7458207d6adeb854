"""The renderer interface every backend implements, and the backend registry.

A renderer is made once for a :class:`~festvis.render.scene.Scene` (mesh, texture,
camera, lights, size) and then turns vertex positions into frames::

    with create_renderer(scene, backend="moderngl") as renderer:
        frame = renderer.render(vertices)      # (H, W, 3) uint8, row 0 at the top

A scene whose ``pixel_format`` is ``"yuv420p"`` gets frames as the H.264 encoder takes
them (:mod:`festvis.render.yuv`): a backend that cannot convert on the GPU
(:meth:`BaseRenderer.native_formats`) converts its RGB frames in NumPy.

Backends: ``moderngl`` (the default: its own shaders on an EGL context, the fastest)
and ``pyrender`` (the optional extra ``festvis[pyrender]``). Both draw the same
shading model, so their frames match up to rasterization details.
"""

from __future__ import annotations

import contextlib
import importlib
from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import UsageError
from .scene import Scene, VertexNormals
from .yuv import rgb_to_yuv420p

#: backend name -> "module:class"
BACKENDS: dict[str, str] = {
    "moderngl": "festvis.render.moderngl_backend:ModernGLRenderer",
    "pyrender": "festvis.render.pyrender_backend:PyrenderRenderer",
}
DEFAULT_BACKEND = "moderngl"


@runtime_checkable
class Renderer(Protocol):
    """What every backend offers."""

    name: str
    scene: Scene

    def render(self, vertices: np.ndarray, normals: np.ndarray | None = None) -> np.ndarray:
        """Render (V, 3) vertex positions in cm to an (H, W, 3) uint8 RGB frame.

        ``normals`` (V, 3), unit length, when the caller has them; else they are
        computed from the vertices.
        """
        ...

    def close(self) -> None:
        """Release the GL context and buffers (idempotent)."""
        ...


class BaseRenderer(ABC):
    """Shared behaviour: vertex checking, the pixel format, use as a context manager."""

    name = "base"

    @classmethod
    def native_formats(cls, size: tuple[int, int]) -> tuple[str, ...]:
        """The pixel formats this backend draws itself at ``size`` (others are converted
        from RGB on the CPU, which costs more than it saves the encoder)."""
        return ("rgb24",)

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._closed = False

    def render(self, vertices: np.ndarray, normals: np.ndarray | None = None) -> np.ndarray:
        """Render (V, 3) vertex positions in cm to an (H, W, 3) uint8 RGB frame.

        ``normals`` (V, 3), unit length, when the caller has them (e.g. from
        :class:`~festvis.render.scene.LinearMeshNormals`); else they are computed from
        the vertices.
        """
        if self._closed:
            raise RuntimeError(f"{self.name} renderer is closed")
        vertices = self.scene.check_vertices(vertices)
        if normals is None:
            normals = self._vertex_normals(vertices)
        else:
            normals = self.scene.check_vertices(normals)
        frame = self._render(vertices, normals)
        if self.scene.pixel_format == "yuv420p" and frame.ndim == 3:
            return rgb_to_yuv420p(frame)
        return frame

    def _vertex_normals(self, vertices: np.ndarray) -> np.ndarray:
        if getattr(self, "_normals", None) is None:
            self._normals = VertexNormals(self.scene.faces, self.scene.n_vertices)
        return self._normals(vertices)

    @abstractmethod
    def _render(self, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """The frame: (H, W, 3) RGB, or already in the scene's pixel format."""

    def can_go_on(self) -> bool:
        """Whether this renderer may draw another video of its scene after this one
        (:func:`festvis.render.reuse.pooled_renderer`): its frames then do not depend on
        those it drew before, and it is not closed. No by default."""
        return False

    def close(self) -> None:
        """Release the GL context and buffers (idempotent)."""
        if not self._closed:
            self._closed = True
            self._release()

    def _release(self) -> None:  # noqa: B027 - optional hook
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort at interpreter exit
        with contextlib.suppress(Exception):
            self.close()


def available_backends() -> tuple[str, ...]:
    """Names of the renderer backends festvis knows (installed or not)."""
    return tuple(BACKENDS)


def create_renderer(scene: Scene, backend: str = DEFAULT_BACKEND) -> Renderer:
    """Make a renderer of the named backend for ``scene``.

    Raises
    ------
    UsageError
        For an unknown backend name.
    ToolError
        When the backend's libraries or an OpenGL (EGL) context are not available.
    """
    return backend_class(backend)(scene)


def backend_class(backend: str = DEFAULT_BACKEND) -> type[BaseRenderer]:
    """The renderer class of the named backend (imports its module, not its libraries).

    Raises
    ------
    UsageError
        For an unknown backend name.
    """
    try:
        target = BACKENDS[backend]
    except KeyError:
        raise UsageError(f"unknown renderer backend {backend!r}; expected one of: "
                         + ", ".join(BACKENDS)) from None
    module_name, class_name = target.split(":")
    return getattr(importlib.import_module(module_name), class_name)
