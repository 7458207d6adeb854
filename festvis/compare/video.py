"""The side-by-side video of a comparison: one head per model, labelled, with the audio.

All models are rendered in one pass per frame (the same scene: mesh, texture, camera,
lights) into one framebuffer, a viewport per model
(:class:`festvis.render.moderngl_backend.GridRenderer`; other backends render each
head on its own), and put into the labelled grid of :mod:`festvis.compare.grid`; the
frames go through :class:`festvis.render.video.FrameWriter`, which muxes the audio in
and writes atomically. The timeline follows :func:`festvis.render.video.plan_timeline`:
the video lasts as long as the longer of the segmentation and the audio.

Where the time of ``festvis compare`` goes (issue 16; ``scripts/profile_compare.py``
takes the command apart, ``scripts/bench_compare_video.py`` times it whole; four models,
3.9 s of speech, 98 frames, heads at 640x480, a 1280x1080 grid; CPU seconds on the
2-core machine at a load of 3 to 4.5, 2026-12-17, so within some 20 %): start-up 0.13-0.22;
imports 0.27-0.39 (the readers, the model, compare), SciPy's interpolators 0.42-0.59
(the spline and pchip models), matplotlib 0.35-0.38, moderngl and the renderer 0.05;
the input and MBROLA 0.08-0.11; the curves at 25 frames/s 0.19, at 100 with the
measures and the analysis 0.40-0.48 (the kinematic limiter 0.34-0.38 of the two); the
plots 1.7-2.3; the other report files 0.17; the renderer's set-up 0.32-0.36; the frames
5.3-5.7 (llvmpipe drawing 348 of the 392 heads, about 15 ms each: 7.9 the mesh into
two targets, 4.0 FXAA, a frame's clear 1.1 and its conversion to yuv420p and read-back
1.7; the other 44 heads are unchanged since the last frame or the same pose as another
model's) and their encoding 1.1-1.2 (ffmpeg, x264 ``veryfast``, subme 1, taking the
yuv420p frames as they come; 1.8-2.1 given RGB). Of these 11 s, the video's chain is
about 6.5: start-up, imports, input, the video's curves, then the frames. So the
command runs the video in a second process (:class:`VideoProcess`), started first: it
sets up its renderer while this one computes the curves at the video's frame rate,
renders from them while this one computes the measures, draws the plots and writes the
report, and llvmpipe's raster threads take what the other core leaves.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from ..progress import progress
from ..segments import Segment
from .grid import compose, compose_yuv420p, layout, yuv_layout_ok

#: What the camera frames: the whole head, or the mouth (lips and the skin around them).
FRAMINGS = ("head", "mouth")
_MOUTH_GROUPS = ("lips", "perioral", "lower_lip", "upper_lip")


def head_scene(model, size: tuple[int, int], view: str = "front", framing: str = "head"):
    """The render scene of ``model``'s head at ``size`` = (width, height) px.

    Antialiased by FXAA, as ``festvis render``'s videos are (multisampling 4x costs
    about twice the rendering time on a CPU rasterizer; the frames differ only along
    edges, see ``tests/test_render_pipeline.py``). The camera frames the head
    (``framing="head"``) or the mouth region (``"mouth"``: the model's lip and
    perioral points) over every corpus viseme, so that no frame
    of any model leaves the picture.
    """
    from ..errors import UsageError
    from ..render.camera import frame_camera
    from ..render.scene import Scene

    alpha = np.asarray(model.viseme_alpha, dtype=float)
    if framing == "head":
        pts = model.render_vertices(alpha).reshape(-1, 3)
    elif framing == "mouth":
        idx = sorted({int(i) for g in _MOUTH_GROUPS if g in model.groups
                      for i in model.groups[g]})
        if not idx:
            raise UsageError("the head model has no lip point groups to frame the mouth by")
        pts = model.points(alpha)[:, idx, :].reshape(-1, 3)
    else:
        raise UsageError(f"unknown framing {framing!r}; expected one of {', '.join(FRAMINGS)}")
    bounds = np.stack([pts.min(axis=0), pts.max(axis=0)])
    camera = frame_camera(bounds, view, size)
    return Scene(faces=model.faces, n_vertices=model.n_vertices, camera=camera, size=size,
                 uv=model.uv, texture=model.texture, samples=1, fxaa=True)


def phone_at(segments: Sequence[Segment], t: float) -> str:
    """The canonical phone (or label) being spoken at time ``t`` s ("" outside)."""
    for s in segments:
        if s.start <= t < s.end:
            return s.phone or s.label
    return ""


def write_side_by_side(target: str | os.PathLike[str], model, labels: Sequence[str],
                       alphas: Sequence[np.ndarray], segments: Sequence[Segment], *,
                       fps: float, cell: tuple[int, int] = (640, 480),
                       audio: str | os.PathLike[str] | None = None, view: str = "front",
                       framing: str = "head", backend: str = "moderngl",
                       quiet: bool = False, drawer: GridDrawer | None = None
                       ) -> tuple[Path, list[str]]:
    """Render every model's trajectory and write them as one labelled grid video.

    Parameters
    ----------
    target
        Output file (``.mp4``; ``.gif`` or a directory of PNGs also work).
    model
        The articulatory head (:class:`festvis.model.ArticulatoryModel`).
    labels
        One name per model.
    alphas
        One (T, 6) trajectory per model, sampled at ``fps`` from time 0; a trajectory
        shorter than the timeline holds its last pose.
    segments
        The utterance (for the phone band under the grid).
    cell
        Size (width, height) of each head in pixels.
    audio
        Sound file to mux in, or None.
    view, framing
        Camera direction (``front``, ``profile``, ``three-quarter``) and what it frames
        (``head`` or ``mouth``).
    drawer
        A :class:`GridDrawer` of ``model`` for ``len(labels)`` heads of ``cell``, made
        beforehand (the video process sets it up while the curves are computed); it
        stays open. Default: one made (and closed) here.

    Returns
    -------
    (Path, list of str)
        The written file and notes (audio/segment mismatch, ...).
    """
    from ..render.video import FrameWriter, output_kind, plan_timeline, read_audio

    notes: list[str] = []
    sound = read_audio(audio) if audio is not None else None
    end = segments[-1].end if segments else 0.0
    timeline = plan_timeline(end, fps, None if sound is None else sound.duration)
    msg = timeline.describe_mismatch()
    if msg:
        notes.append(msg)
    grid = layout(len(labels), cell)
    n = timeline.n_frames
    with contextlib.ExitStack() as stack:
        if drawer is None:
            scene = head_scene(model, (int(cell[0]), int(cell[1])), view, framing)
            drawer = stack.enter_context(GridDrawer(
                model, scene, len(labels), backend, cols=grid.cols,
                yuv=output_kind(target) == "video"))
        elif drawer.n_cells != len(labels) or drawer.scene.size != grid.cell:
            raise ValueError(f"the drawer draws {drawer.n_cells} heads of "
                             f"{drawer.scene.size}, not {len(labels)} of {grid.cell}")
        elif drawer.pixel_format == "yuv420p" and output_kind(target) != "video":
            raise ValueError("a drawer of yuv420p frames draws for a video file only")
        writer = stack.enter_context(FrameWriter(target, fps=fps, size=grid.size, audio=sound,
                                                 n_frames=n, pixel_format=drawer.pixel_format))
        cells = stack.enter_context(contextlib.closing(drawer.cells(alphas, n)))
        put = compose_yuv420p if drawer.pixel_format == "yuv420p" else compose
        frames = (put(c, labels, grid, phone_at(segments, k / fps))
                  for k, c in enumerate(cells))
        for frame in progress(frames, total=n, desc="side-by-side", quiet=quiet, unit="frame"):
            writer.append(frame, copy=False)  # compose makes a fresh array
        notes += writer.notes
    return Path(target), notes


class GridDrawer:
    """The renderer of a grid video's heads, set up once: draws each frame's heads.

    With the moderngl backend all heads of a frame are drawn in one pass into one
    framebuffer (:class:`festvis.render.moderngl_backend.GridRenderer`, ``cols``
    cells to a row: one upload and one read-back per frame, FXAA cell by cell); other
    backends render each head on its own. With ``yuv`` (for a video) the grid is
    converted to yuv420p on the GPU where its sizes allow
    (:func:`festvis.compare.grid.yuv_layout_ok`,
    :meth:`~festvis.render.moderngl_backend.GridRenderer.grid_formats`):
    :attr:`pixel_format` says which. Making one costs a few tenths of a second
    (the GL context, shaders, the texture's mipmaps, the normals' quadratic form):
    ``festvis compare``'s video process makes it while the curves are computed.
    """

    def __init__(self, model, scene, n_cells: int, backend: str = "moderngl", *,
                 cols: int = 2, yuv: bool = False) -> None:
        import dataclasses

        from ..render.animate import mesh_normals
        from ..render.base import create_renderer

        self.model, self.scene, self.n_cells = model, scene, int(n_cells)
        #: what :meth:`cells` yields: "rgb24" images, or "yuv420p" (Y, Cb, Cr) planes
        self.pixel_format = "rgb24"
        self._normals = mesh_normals(model)  # per frame a quadratic form in alpha
        if backend == "moderngl":
            from ..render.moderngl_backend import GridRenderer
            from ..render.scene import with_fixed_first

            # the triangles no parameter moves first: drawn once (Scene.fixed_faces)
            basis = getattr(model, "channel_basis", model.render_basis)
            scene = with_fixed_first(scene, np.asarray(basis))
            if yuv and yuv_layout_ok(layout(self.n_cells, scene.size)) and "yuv420p" in \
                    GridRenderer.grid_formats(scene.size, self.n_cells, cols):
                # converted on the GPU: ffmpeg takes the frames as they come
                self.pixel_format = "yuv420p"
                scene = dataclasses.replace(scene, pixel_format="yuv420p")
            grid = GridRenderer(scene, self.n_cells, cols)
            self._renderer = grid
            self._draw = grid.render_cells
        else:
            single = create_renderer(scene, backend)
            self._renderer = single

            def draw(vs, ns):
                return [single.render(v, nr) for v, nr in zip(vs, ns, strict=True)]

            self._draw = draw

    def cells(self, alphas: Sequence[np.ndarray], n_frames: int) -> Iterator[list[np.ndarray]]:
        """Each video frame's heads, one (H, W, 3) image per trajectory in ``alphas``
        (with :attr:`pixel_format` yuv420p: its (Y, Cb, Cr) planes).

        With the moderngl backend the images are views into the renderer's read-back
        buffer, valid until the next frame is asked for. Vertices come in one matrix
        product per model per :data:`~festvis.render.animate.CHUNK_FRAMES` frames,
        normals as a quadratic form in alpha; a trajectory shorter than ``n_frames``
        holds its last pose.
        """
        from ..render.animate import CHUNK_FRAMES, model_channels

        if len(alphas) != self.n_cells:
            raise ValueError(f"{len(alphas)} trajectories for {self.n_cells} heads")
        model = self.model
        alphas = [model_channels(model, a) for a in alphas]  # with a tongue rig: its channels
        for start in range(0, n_frames, CHUNK_FRAMES):
            ks = np.arange(start, min(n_frames, start + CHUNK_FRAMES))
            rows = [a[np.minimum(ks, len(a) - 1)] for a in alphas]
            verts = [model.render_vertices(r) for r in rows]
            for j in range(len(ks)):
                yield self._draw([v[j] for v in verts], [self._normals(r[j]) for r in rows])

    def close(self) -> None:
        """Release the renderer (idempotent)."""
        self._renderer.close()

    def __enter__(self) -> GridDrawer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def grid_cells(model, scene, alphas: Sequence[np.ndarray], n_frames: int,
               backend: str = "moderngl", *, cols: int = 2) -> Iterator[list[np.ndarray]]:
    """Each video frame's heads, one (H, W, 3) image per trajectory in ``alphas``
    (:meth:`GridDrawer.cells` of a drawer made for them, closed at the end)."""
    with GridDrawer(model, scene, len(alphas), backend, cols=cols) as drawer:
        yield from drawer.cells(alphas, n_frames)


#: What the video process imports before it gets its job (while this one starts).
VIDEO_MODULES = ("festvis.model", "festvis.render.moderngl_backend", "festvis.render.animate",
                 "festvis.render.video", "imageio.v2", "festvis.compare.video")


class VideoProcess:
    """The side-by-side video written by a second process, set up before the curves exist.

    ``festvis compare``'s two cores (issue 16): made with what the renderer needs (the
    head, the number of heads, their size, the camera), the process starts at once,
    loads the head and makes its :class:`GridDrawer` (GL context, shaders, texture,
    normals) while this process computes the curves at the video's frame rate;
    :meth:`start` hands it those curves, and it renders and encodes the video (ffmpeg,
    a third process) while this one computes the measures, draws the plots and writes
    the report; :meth:`finish` waits for the video (a video file: its frames are
    converted to yuv420p on the GPU where the sizes allow) and returns its notes. The process
    is a fresh interpreter (:class:`festvis.compare.beside.Beside`), not a fork, so no
    GL state is inherited. Without a Python executable to start, :meth:`finish` renders
    the video here. Leaving the ``with`` block by an exception ends the process; the
    video it was writing is never completed (:class:`festvis.render.video.FrameWriter`
    writes atomically).

    Parameters
    ----------
    head
        What :func:`festvis.model.load_model` loads the head from (a path, or None for
        the bundled head; the other process loads it too), or the model itself.
    n_models
        The number of heads in the grid.
    cell, view, framing, backend
        As :func:`write_side_by_side`'s.
    """

    def __init__(self, head, n_models: int, *, cell: tuple[int, int] = (640, 480),
                 view: str = "front", framing: str = "head",
                 backend: str = "moderngl") -> None:
        from .beside import Beside, available

        self._setup = (head, int(n_models), (int(cell[0]), int(cell[1])), view, framing,
                       backend)
        self._job: dict | None = None
        self.target: Path | None = None
        self._beside = Beside(preload=VIDEO_MODULES) if available() else None
        if self._beside is not None:
            self._beside.submit(_video_job, *self._setup, more=True)

    def start(self, target: str | os.PathLike[str], labels: Sequence[str],
              alphas: Sequence[np.ndarray], segments: Sequence[Segment], *, fps: float,
              audio: str | os.PathLike[str] | None = None, quiet: bool = False) -> None:
        """Hand over the video's curves: the other process renders ``target`` from now on.

        The arguments are :func:`write_side_by_side`'s; ``alphas`` at ``fps``.
        """
        if self._job is not None:
            raise RuntimeError("the video was already started")
        self.target = Path(target)
        self._job = {"target": str(target), "labels": list(labels),
                     "alphas": [np.asarray(a, dtype=float) for a in alphas],
                     "segments": list(segments), "fps": float(fps),
                     "audio": None if audio is None else str(audio), "quiet": bool(quiet)}
        if self._beside is not None:
            self._beside.send(self._job)

    def finish(self) -> list[str]:
        """Wait for the video (or, without a second process, render it here); its notes.

        The other process's error (a :class:`~festvis.errors.FestvisError` too) is
        raised here.
        """
        if self._job is None:
            raise RuntimeError("the video was never started")
        if self._beside is not None:
            return self._beside.wait()
        head, _, cell, view, framing, backend = self._setup
        _, notes = write_side_by_side(model=_load_head(head), cell=cell, view=view,
                                      framing=framing, backend=backend, **self._job)
        return notes

    def stop(self) -> None:
        """End the other process if it still runs."""
        if self._beside is not None:
            self._beside.stop()

    def __enter__(self) -> VideoProcess:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._beside is not None:
            self._beside.__exit__(exc_type, exc, tb)


def _load_head(head):
    """The model ``head`` is, or the one :func:`festvis.model.load_model` loads from it."""
    if head is None or isinstance(head, (str, os.PathLike)):
        from ..model import load_model

        return load_model(head)
    return head


def _video_job(head, n_models: int, cell: tuple[int, int], view: str, framing: str,
               backend: str) -> list[str]:
    """The video process's job: set up the drawer, receive the curves, write; the notes."""
    from .beside import receive

    model = _load_head(head)
    grid = layout(n_models, cell)
    scene = head_scene(model, cell, view, framing)
    with GridDrawer(model, scene, n_models, backend, cols=grid.cols, yuv=True) as drawer:
        try:
            job = receive()
        except EOFError:  # this process was told to stop before the curves came
            return []
        _, notes = write_side_by_side(model=model, cell=cell, view=view, framing=framing,
                                      backend=backend, drawer=drawer, **job)
    return notes
