"""What the videos of a batch share: their scene and the renderer that drew the last one.

A batch worker makes one short stimulus after another of the same head and look. Inside
:func:`sharing` (the batch's workers are), a video's scene is kept per model and look
(:func:`kept_scene`: the camera framed and the triangles ordered once), and its renderer
is kept for the next video of that very scene (:func:`pooled_renderer`): the renderer's
buffers, programs and the picture of the fixed triangles are then made once per worker,
not once per item. A renderer that goes on draws the next video's frames as it would draw
more frames of the same video, which are the pixels a new renderer draws (the moderngl
renderer's frames do not depend on the frames before: ``tests/test_render_pool.py``).

Outside :func:`sharing` every video makes its own scene and renderer, as a single
``festvis render`` does: nothing is held after the video, and a program that changes the
renderer's code or settings between videos (a test, a benchmark) gets renderers made
with them.
"""

from __future__ import annotations

import contextlib
import os
import threading
import weakref
from collections.abc import Callable, Hashable, Iterator
from typing import Any

from .base import DEFAULT_BACKEND, BaseRenderer, Renderer, create_renderer
from .scene import Scene

#: How many idle renderers are kept (about 15 MB each at 640x480), per process.
IDLE_RENDERERS = 2
#: How many scenes are kept per model (the looks of one batch: views, sizes).
SCENES_PER_MODEL = 8

_LOCK = threading.RLock()
_depth = 0  # how many sharing() scopes are open in this process (all threads)
#: idle renderers, the most recently returned last: (process id, backend, renderer)
_IDLE: list[tuple[int, str, BaseRenderer]] = []
#: model -> {key: Scene}; weak, so that a model no longer used takes its scenes with it
_SCENES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@contextlib.contextmanager
def sharing() -> Iterator[None]:
    """Within this block (of any thread) videos share scenes and renderers; when the
    outermost block ends, the kept renderers are closed and the scenes forgotten."""
    global _depth
    with _LOCK:
        _depth += 1
    try:
        yield
    finally:
        with _LOCK:
            _depth -= 1
            last = _depth == 0
        if last:
            forget()


def share_for_good() -> None:
    """Share from now on, for the life of the process (a batch's worker process)."""
    global _depth
    with _LOCK:
        _depth += 1


def is_sharing() -> bool:
    """Whether a :func:`sharing` block is open (or :func:`share_for_good` was called)."""
    return _depth > 0


def forget() -> None:
    """Close the kept renderers (their GL buffers are freed) and forget the kept scenes."""
    with _LOCK:
        idle = [entry for entry in _IDLE if entry[0] == os.getpid()]
        _IDLE.clear()
        _SCENES.clear()
    for _, _, renderer in idle:
        renderer.close()


def kept_scene(model, key: Hashable, make: Callable[[], Scene]) -> Scene:
    """``make()``, kept per model object and ``key`` while :func:`sharing` (then the same
    object for the same model and key, so that its renderer can go on); else made anew."""
    if not is_sharing():
        return make()
    return kept_per_model(_SCENES, model, key, make)


def kept_per_model(store: weakref.WeakKeyDictionary, model, key: Hashable,
                   make: Callable[[], Any], keep: int = SCENES_PER_MODEL) -> Any:
    """``make()``, kept in ``store`` per model object and ``key`` (at most ``keep`` keys a
    model: beyond, the model's are dropped and kept anew).

    Models are immutable (frozen dataclasses compared by identity), so the object
    identifies its geometry, and a weak store lets a model no longer used take its
    entries with it. A model that cannot be weakly referenced, or a key that cannot be
    hashed (a list for a colour), is not kept: ``make()`` each time.
    """
    try:
        hash(key)
        per_model = store.setdefault(model, {})
    except TypeError:
        return make()
    value = per_model.get(key)
    if value is None:
        if len(per_model) >= keep:
            per_model.clear()
        value = per_model[key] = make()
    return value


@contextlib.contextmanager
def pooled_renderer(scene: Scene, backend: str = DEFAULT_BACKEND) -> Iterator[Renderer]:
    """A renderer of ``scene`` for one video: while :func:`sharing`, the one kept from an
    earlier video of this very scene object where there is one, kept again afterwards if
    it can go on (:meth:`~festvis.render.base.BaseRenderer.can_go_on`); otherwise a new
    one (:func:`~festvis.render.base.create_renderer`), closed after the video. One that
    raised, or whose video was left unfinished, is closed. Each renderer serves one
    caller at a time (a thread that finds none idle makes its own)."""
    renderer = _take_idle(scene, backend) if is_sharing() else None
    if renderer is None:
        renderer = create_renderer(scene, backend)
    try:
        yield renderer
    except BaseException:
        renderer.close()
        raise
    if is_sharing() and renderer.can_go_on():
        _keep_idle(backend, renderer)
    else:
        renderer.close()


def _take_idle(scene: Scene, backend: str) -> BaseRenderer | None:
    with _LOCK:
        for k, (pid, name, renderer) in enumerate(_IDLE):
            if pid == os.getpid() and name == backend and renderer.scene is scene:
                del _IDLE[k]
                break
        else:
            return None
    if renderer.can_go_on():
        return renderer
    renderer.close()
    return None


def _keep_idle(backend: str, renderer: BaseRenderer) -> None:
    """Keep ``renderer`` idle, the most recent :data:`IDLE_RENDERERS`; close older ones
    (and this one, where the last :func:`sharing` block ended meanwhile, in another
    thread). A parent's (before a fork) are forgotten, not released: not this process's."""
    with _LOCK:
        if _depth == 0:
            dropped = [renderer]
        else:
            mine = [entry for entry in _IDLE if entry[0] == os.getpid()]
            mine.append((os.getpid(), backend, renderer))
            _IDLE[:] = mine[-IDLE_RENDERERS:]
            dropped = [old for _, _, old in mine[:-IDLE_RENDERERS]]
    for old in dropped:
        old.close()


__all__ = ["forget", "is_sharing", "kept_per_model", "kept_scene", "pooled_renderer",
           "share_for_good", "sharing"]
