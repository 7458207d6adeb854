"""The offline web player: one self-contained HTML page that plays the animated head.

The page embeds, as text, the vendored three.js build (``vendor/three.min.js``, r159, MIT),
the GLB that :mod:`festvis.export.animated` writes (one morph-weight animation per
coarticulation model, so several models play side by side from the same clock), the sound
(WAV, base64) and the cameras of festvis's three views (the same framing as ``festvis
render``). It loads nothing: no URL is fetched, the texture is decoded from the embedded
bytes with ``createImageBitmap`` and the sound with Web Audio, and the page's content
security policy (``default-src 'none'``) forbids any request, so it opens from ``file://``.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Sequence
from importlib import resources
from typing import Any

import numpy as np

from ..errors import UsageError
from ..fileio import read_input_bytes
from .animated import animated_document
from .gltf import METRES_PER_CM, glb_bytes

VIEWS = ("front", "profile", "three-quarter")


def _text(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def view_cameras(model, size: tuple[int, int], framing: str = "head") -> dict[str, Any]:
    """festvis's camera and world light directions for each view, in glTF units (m)."""
    from ..render import RenderOptions
    from ..render.animate import model_scene

    out = {}
    for view in VIEWS:
        scene = model_scene(model, RenderOptions(view=view, framing=framing, size=size))
        cam = scene.camera
        out[view] = {
            "eye": [float(x) * METRES_PER_CM for x in cam.eye],
            "target": [float(x) * METRES_PER_CM for x in cam.target],
            "up": [float(x) for x in cam.up],
            "fov_y": float(cam.fov_y),
            "near": float(cam.near) * METRES_PER_CM,
            "far": float(cam.far) * METRES_PER_CM,
            "lights": [[float(x) for x in d] for d, _ in scene.world_lights()],
        }
    return out


def player_page(model, curves_list: Sequence, *, audio: str | os.PathLike[str] | None = None,
                audio_source: str = "", size: tuple[int, int] = (640, 480),
                view: str = "front", background: tuple[float, float, float] = (1.0, 1.0, 1.0),
                title: str = "festvis player") -> str:
    """The HTML text of the player for ``curves_list`` (one panel per coarticulation model).

    Parameters
    ----------
    model
        The articulatory model the curves were computed with.
    curves_list
        One :class:`festvis.curves.Curves` per model, same frames.
    audio
        A WAV file to play with the animation (embedded), or ``None``.
    size
        Each panel's (width, height) in pixels.
    view
        The view shown first (the page switches between all three).
    background
        sRGB colour 0..1 behind the head.
    """
    from ..render.scene import DEFAULT_LIGHTS, Scene

    if view not in VIEWS:
        raise UsageError(f"unknown view {view!r}; expected one of: {', '.join(VIEWS)}")
    sound_bytes = None
    if audio is not None:
        sound_bytes = read_input_bytes(audio, "audio")
        if sound_bytes[:4] != b"RIFF" or sound_bytes[8:12] != b"WAVE":
            raise UsageError(f"{audio}: the player embeds WAV sound; convert it to WAV first")
    doc, binary = animated_document(model, curves_list,
                                    audio_name=None if audio is None else "embedded",
                                    audio_source=audio_source)
    glb = glb_bytes(doc, binary)
    first = curves_list[0]
    config = {
        "fps": float(first.fps), "n_frames": int(first.n_frames), "size": list(size),
        "view": view, "background": [float(c) for c in background],
        "models": [c.coarticulation for c in curves_list],
        "cameras": view_cameras(model, size),
        "lights": [{"intensity": float(light.intensity)} for light in DEFAULT_LIGHTS],
        "ambient": float(Scene.__dataclass_fields__["ambient"].default),
    }
    labels = "".join(f'<div style="width:{size[0]}px">{html.escape(c.coarticulation)}</div>'
                     for c in curves_list)
    note = ("synthetic generic head; " if model.synthetic else "") + (
        "sound: " + html.escape(audio_source) if audio is not None else "no sound")
    parts = {
        "@TITLE@": html.escape(title),
        "@LABELS@": labels,
        "@NOTE@": note,
        "@CONFIG@": json.dumps(config).replace("</", "<\\/"),
        "@GLB@": base64.b64encode(glb).decode("ascii"),
        "@AUDIO@": "" if sound_bytes is None else base64.b64encode(sound_bytes).decode("ascii"),
        "@THREE@": _text("vendor/three.min.js"),
        "@PLAYER@": _text("static/player.js"),
    }
    for script in ("@THREE@", "@PLAYER@"):
        if "</script" in parts[script].lower():
            raise AssertionError(f"{script} would end its <script> element early")
    page = _text("static/player.html")
    # one pass, so that no inserted text is searched for placeholders again
    import re

    return re.sub("|".join(map(re.escape, parts)), lambda m: parts[m.group(0)], page)


def mouth_opening_px(image: np.ndarray, box: tuple[int, int, int, int],
                     threshold: float = 0.25) -> int:
    """Dark pixels (relative luminance below ``threshold``) inside ``box`` of an RGB image.

    The measure the player's test compares with festvis's own video: the oral cavity and
    the gap between the lips render dark, the skin, lips and teeth light, so the dark area
    in the mouth region grows with the mouth opening. ``box`` is (x0, y0, x1, y1) pixels.
    """
    x0, y0, x1, y1 = box
    rgb = np.asarray(image, dtype=np.float64)[y0:y1, x0:x1, :3] / 255.0
    lum = rgb @ np.array([0.2126, 0.7152, 0.0722])
    return int((lum < threshold).sum())
