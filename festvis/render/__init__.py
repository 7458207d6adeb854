"""Rendering: the talking head as frames, and frames as video with sound.

* :mod:`~festvis.render.scene` -- what is drawn (mesh, texture, lights, background);
* :mod:`~festvis.render.camera` -- front, profile, three-quarter views, automatic framing;
* :mod:`~festvis.render.base` -- the :class:`Renderer` interface and backend registry
  (``moderngl``, the default, and ``pyrender``);
* :mod:`~festvis.render.video` -- MP4 (H.264 + AAC), GIF and PNG output, the timeline;
* :mod:`~festvis.render.animate` -- parameters to frames to video (:func:`render_curves`);
* :mod:`~festvis.render.probe` -- reading a written video back.

Importing this package is cheap: moderngl, pyrender and imageio are imported only when a
renderer or writer is made.
"""

from __future__ import annotations

from .animate import (
    FRAMINGS,
    RenderOptions,
    RenderResult,
    framing_bounds,
    iter_frames,
    model_bounds,
    model_scene,
    render_animation,
    render_curves,
    render_still,
)
from .base import BACKENDS, DEFAULT_BACKEND, Renderer, available_backends, create_renderer
from .camera import VIEWS, Camera, frame_camera
from .scene import Light, LinearMeshNormals, Scene, VertexNormals, parse_color
from .video import (
    EncoderSettings,
    FrameWriter,
    Timeline,
    TimelineWarning,
    output_kind,
    plan_timeline,
    read_audio,
    write_frames,
)

__all__ = [
    "BACKENDS", "DEFAULT_BACKEND", "FRAMINGS", "VIEWS", "Camera", "EncoderSettings",
    "FrameWriter", "Light", "LinearMeshNormals", "RenderOptions", "RenderResult", "Renderer",
    "Scene", "Timeline", "TimelineWarning", "VertexNormals", "available_backends",
    "create_renderer", "frame_camera", "framing_bounds", "iter_frames", "model_bounds",
    "model_scene", "output_kind", "parse_color", "plan_timeline", "read_audio",
    "render_animation", "render_curves", "render_still", "write_frames",
]
