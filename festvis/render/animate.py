"""From articulatory parameters to frames to a video: the rendering pipeline.

``render_curves(curves, model, "out.mp4", audio="speech.wav")`` is the whole job:
plan the timeline (frames against segments and audio, see
:func:`festvis.render.video.plan_timeline`), frame the head with the chosen camera,
turn each frame's six parameters into render vertices (one matrix product), render
them, and stream the frames to the writer, which muxes in the audio.

Where a frame's time goes (bundled MakeHuman head, 5,138 vertices / 10,112 triangles,
head and shoulders, 640x480, FXAA, Mesa llvmpipe 22.3 on 2 cores, one raster thread;
CPU time of each GL step alone with ``glFinish``, the minimum of 5 x 100 repetitions on
a shared machine, so +-0.5 ms; issue 16, first round, before the changes listed after
this list):

* vertices (``einsum``, no BLAS threads) and normals (a quadratic form in alpha) on the
  CPU: 0.06 + 0.22 ms, FXAA's bands 0.32 ms (a vertex shader would save little);
* the draw, 8.9 ms: clear 0.3 ms, triangle set-up 1 ms (of 10,112 triangles 6,869 face
  the camera, median 10 px), rasterization and depth 2.6 ms (front-facing area 215,000
  px for 97,000 visible: the mouth's inside, the teeth and the eyeballs; shading
  overdraw is under 10 %), the texture's trilinear filtering 2.5 ms, the shading 2.4 ms
  (the sRGB decode and gamma as polynomials; with ``pow`` 1.6 ms more); the torso below
  the neck is 1.8 ms of it. Trilinear was kept: filtering from the nearest mipmap
  changes 0.8 % of the pixels by up to 44 levels. The texture is stored as RGBA, which
  llvmpipe samples on its fast path (0.2 ms less than RGB);
* FXAA: 8 ms as one pass (its branch runs both sides on llvmpipe), 3.5 ms as the two
  passes of :mod:`~festvis.render.moderngl_backend` over the whole frame, 2-2.5 ms in
  the bands around the mesh (46 % of the frame): the edge marks 1.3 ms, the blend 0.4 ms;
  4x multisampling instead: about 15 ms more;
* read-back: RGB 0.51 ms (llvmpipe converts from RGBA on the CPU), or the yuv420p
  conversion pass with its read-back 0.81 ms (:mod:`festvis.render.yuv`);
* llvmpipe's own raster threads: 0.5-2.7 ms a frame of hand-over (19.8 ms a frame with
  two, 17.1 ms with none, before the shader work), which is why helper processes draw on
  one thread each (:mod:`~festvis.render.parallel`);
* ffmpeg: 5.3 ms with RGB frames and x264 ``veryfast`` (1.3 ms of it swscale's RGB to
  yuv420p), 3.1 ms then: yuv420p frames from the GPU and x264's sub-pixel refinement 1
  instead of 2 (:class:`~festvis.render.video.EncoderSettings`; files 10 % larger at the
  same fidelity). ``superfast`` would save 0.4 ms more but writes 3 times larger files,
  ``ultrafast`` 5.5 times.

Counted in instructions instead (valgrind's callgrind, which the shared machine's noise
does not touch; the same head and frame, 10 frames of speech; issue 16, second round):
84.6 M a frame before this round, 77.3 M after it. Of the 77.3 M: the surface's fragment
shader 25 M (llvmpipe shades 4x4 blocks, and triangles of about 10 px make that 443,000
shaded lanes for 107,500 covered pixels; the texture and its sRGB decode are 6 M of it,
the gamma 0.5 M), llvmpipe's rasterization and set-up about 20 M, FXAA's marks 8 M and
blend 6 M (23,000 of the 143,000 pixels in its boxes are marked), the yuv420p pass 3 M,
the vertex shader 2 M, Python and NumPy about 4 M; each draw call costs about 58,000.
This round took 7.3 M off: FXAA's mark pass writes the frame's colour in the boxes of
this frame and the one before instead of the draw writing every pixel twice (1.9 M), the
triangles drawn nearest first (1.4 M, :func:`~festvis.render.scene.front_to_back`), the
yuv420p pass only where the frame changed (1.6 M), FXAA's bands drawn as fewer boxes
(1.8 M), FXAA's boxes in vectorized NumPy (0.1 ms). Outside the renderer (``perf`` over
a whole video): OpenBLAS's threads spun after the set-up's few products (0.3 ms a frame;
now one BLAS thread while a video is made), ffmpeg's AAC ``twoloop`` coder took 0.6 ms a
frame (``fast``: 0.25 ms), x264 1.9 ms on its own threads and 1.7 ms on one, and the
normals read 4.8 MB of coefficients a frame where a neutral tongue and open lids need a
third of them. Left: half the triangles (below the neck, and others far from the
mouth) move by 0.01 cm or less; a frame of only the others takes 38 % fewer instructions
(an upper bound: FXAA then has less to smooth too). Drawing those once and the moving
part over them each frame needs a basis in which they are exactly still: the next step.

Issue 16, third round: per-vertex shading under grey lights sends the diffuse and
specular terms as one float each (:data:`~festvis.render.moderngl_backend.GREY_VERTEX_SHADERS`,
the same bytes): 75.3 M instructions a frame. Instructions are not time, though: in CPU
time (``glFinish`` after each step, median of 200 frames) the clear takes 0.4 ms, the draw
7.7 ms, FXAA's boxes 0.4 ms, its marks 1.6 ms and blend 1.1 ms, the yuv420p pass with
the read-back 0.6 ms; of the draw, the texture's trilinear filtering is about 3.5 ms
(the whole frame takes 8.7 ms with a shader that samples no texture, against 11.5-12.8
ms), though only 6 M instructions (llvmpipe fetches texels with gathers, each one
instruction to callgrind, and waits for their memory). It stays: one level (no mipmaps) would save
about 1.5 ms, and the first round measured that filtering from the nearest mipmap
alone changes 0.8 % of the pixels by up to 44 levels.

Issue 16, fourth round: what no parameter moves is drawn once. The bundled head keeps
its skull (scalp, ears, eyeballs, upper teeth) and shoulders exactly still
(:attr:`~festvis.model.articulatory.ArticulatoryModel.fixed_vertices`), and a video's
triangles that no channel moves go first in its scene, then those only the blinks move
(:func:`~festvis.render.scene.fixed_first`: 3,132 and 928 of the 10,112). The renderer
draws them once into a picture (colour and depth) that each frame starts from, copied in
0.1 ms, and smooths and converts only around the moving triangles
(:meth:`~festvis.render.moderngl_backend.ModernGLRenderer._start_from_fixed`): the same
bytes as drawing everything. Callgrind, 10 frames of speech with the blinks' channel:
75.3 M instructions a frame before, 52.6 M after (without FXAA 56.9 M and 40.2 M). CPU
time (``glFinish`` after each step, median of 200 frames, the start of the frame
included): 13.9 ms a frame before, 9.5 ms after; the draw 8.4 -> 5.1 ms, FXAA with its
boxes 3.8 -> 3.1 ms (the moving triangles' boxes, ``triangle_bands``, 0.5 ms of Python of
it), the yuv420p pass and read-back 1.0 -> 0.7 ms. ``festvis compare``'s grid does the
same with one picture of all its cells.

Issue 16, fifth round: a batch worker makes one short video after another of the same
head and look. The scene of such a video (the camera framed, the triangles ordered) is
kept per model (:func:`_job_scene`), and the renderer of the last video goes on with the
next one (:mod:`festvis.render.reuse`): its buffers, programs and the
picture of the fixed triangles are made once per worker instead of once per item, and
the frames are the bytes a new renderer draws (``tests/test_render_pool.py``). Per item
(``scripts/profile_batch_item.py``, 640x480, the steady items): the scene 0.013 s and the
renderer 0.016 s before, none after; the frames 22.2 -> 21.6 ms each (the first no longer
draws the picture); 1.98 -> 1.90 s of CPU an item in all.

Rendering and encoding overlap: the writer hands frames to ffmpeg on its own thread
(:class:`~festvis.render.video.FrameWriter`); a long video on idle cores is also drawn
by helper processes, so that the cores are busy for the whole video; the end-to-end
rate is then bound by the sum of the CPU times on the cores together.
"""

from __future__ import annotations

import contextlib
import os
import warnings
import weakref
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..options import check_limits
from ..progress import progress
from .base import DEFAULT_BACKEND, backend_class
from .blinks import blink_basis, frame_weights
from .camera import frame_camera
from .parallel import (
    FrameJob,
    helper_count,
    one_raster_thread,
    parallel_frames,
    render_frames,
    start_helpers,
)
from .reuse import kept_per_model, kept_scene, pooled_renderer
from .scene import LinearMeshNormals, Scene, front_to_back, with_fixed_first
from .video import (
    Audio,
    EncoderSettings,
    FrameWriter,
    Timeline,
    TimelineWarning,
    cut_range,
    output_kind,
    plan_timeline,
    read_audio,
)
from .yuv import frame_shape

ANTIALIAS = ("fxaa", "msaa", "none")

#: The default background, ``#6b737a``: a neutral mid grey (a touch cool, so the skin stands
#: out), not white, which glares around a face and flattens the hair and the pale skin.
BACKGROUND_HEX = "#6b737a"
DEFAULT_BACKGROUND = (107 / 255, 115 / 255, 122 / 255)

#: Frames whose vertices are computed in one matrix product (bounds memory for long videos).
CHUNK_FRAMES = 64


@dataclass(frozen=True)
class RenderOptions:
    """How frames look.

    Attributes
    ----------
    view
        ``"front"``, ``"profile"`` or ``"three-quarter"``.
    framing
        ``"shoulders"`` (head and shoulders, the default for speech: the head spans
        :data:`SHOULDERS_HEAD_SHARE` of the width), ``"head"`` (the whole head),
        ``"face"`` (crown to chin) or ``"mouth"`` (close-up).
    size
        (width, height) in pixels.
    background
        sRGB colour in 0..1 (default :data:`DEFAULT_BACKGROUND`, a neutral grey).
    backend
        ``"moderngl"`` (default) or ``"pyrender"``.
    antialias
        ``"fxaa"`` (the default for video: a post-process, cheap on a CPU renderer),
        ``"msaa"`` (multisampling with ``samples`` per pixel: the sharpest edges, about
        twice the rendering time of FXAA on llvmpipe) or ``"none"``. pyrender always
        multisamples 4x.
    samples
        Samples per pixel for ``antialias="msaa"``.
    shading
        ``"vertex"`` (lighting per vertex, the fast default) or ``"pixel"``.
    fov_y
        Vertical field of view in degrees.
    margin
        Free border around the head as a fraction of the image half-height.
    transparent
        A transparent background (``--background transparent``): frames are RGBA, for
        PNG frames and WebM (VP9 with alpha); see :func:`iter_rgba_frames`.
    blinks, blink_seed
        Seeded eye blinks in a video (``--no-blinks`` turns them off; see
        :mod:`festvis.render.blinks`): the same seed, the same blinks. Stills never blink.
    """

    view: str = "front"
    framing: str = "shoulders"
    size: tuple[int, int] = (640, 480)
    background: tuple[float, float, float] = DEFAULT_BACKGROUND
    backend: str = DEFAULT_BACKEND
    antialias: str = "fxaa"
    samples: int = 4
    shading: str = "vertex"
    fov_y: float = 20.0
    margin: float = 0.08
    transparent: bool = False
    blinks: bool = True
    blink_seed: int = 0

    def __post_init__(self) -> None:
        # the frame size and samples are checked against the one table of limits
        check_limits(size=self.size, samples=self.samples)
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))


@dataclass
class RenderResult:
    """What :func:`render_curves` wrote."""

    path: Path
    kind: str
    timeline: Timeline
    notes: list[str] = field(default_factory=list)


#: What the camera frames: head and shoulders (the default for speech), the whole head, the
#: face (crown to chin) or the mouth.
FRAMINGS = ("shoulders", "head", "face", "mouth")

_FRAMING_LANDMARKS = {
    "face": ("eye_left_outer", "eye_right_outer", "eye_left_upper", "eye_right_upper",
             "gonion_left", "gonion_right", "menton", "nose_tip"),
    "mouth": ("lip_corner_left", "lip_corner_right", "subnasale", "menton", "pogonion"),
}
#: Extra room around the landmark box, cm: (x, y below, y above); the face box reaches
#: up from the eyes to the brows and forehead (and :func:`framing_points` on to the crown).
_FRAMING_PAD = {"face": (0.8, 0.8, 3.0), "mouth": (0.8, 0.5, 0.5)}
#: Head-and-shoulders framing: the head (ear to ear) spans this share of the frame width
#: (see :func:`~festvis.render.camera.shoulders_camera`). On the bundled head at 640x480,
#: measured on the render (tests/test_framing.py): the head at the eyes 0.43 of the width,
#: the face between the cheeks at the nose tip 0.38, at the mouth corners 0.30; the top of
#: the shoulders fills the bottom row. 0.5 would leave no shoulders in a 4:3 frame.
SHOULDERS_HEAD_SHARE = 0.45
#: ... and the top of the head this share of the half-height below the top edge.
SHOULDERS_TOP_MARGIN = 0.06


def framing_bounds(model, framing: str = "head") -> np.ndarray:
    """(2, 3) box in cm that the camera frames.

    ``head`` is :func:`model_bounds` (so is ``shoulders``: the head it is framed on);
    ``face`` and ``mouth`` are boxes around the model's landmarks (eyes, jaw angles, chin,
    nose tip; lip corners, subnasale, chin) over all corpus visemes, padded. A model
    without those landmarks gets the whole head.

    The box is computed once per model and framing and then kept (it takes every
    render vertex at every viseme, a noticeable part of a short video's rendering
    time otherwise); see :func:`_cached_bounds` for when it is recomputed.
    """
    if framing not in FRAMINGS:
        raise UsageError(f"unknown framing {framing!r}; expected one of: {', '.join(FRAMINGS)}")
    if framing in ("head", "shoulders"):
        return model_bounds(model)
    return _cached_bounds(model, framing, _framing_bounds)


def _framing_bounds(model, framing: str) -> np.ndarray:
    names = _FRAMING_LANDMARKS[framing]
    landmarks = getattr(model, "landmarks", {}) or {}
    if not all(n in landmarks for n in names):
        return _model_bounds(model)
    alphas = np.vstack([np.zeros((1, 6)), np.asarray(model.viseme_alpha, dtype=float)])
    pts = model.points(alphas)[:, [landmarks[n] for n in names]].reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    px, below, above = _FRAMING_PAD[framing]
    return np.array([lo - np.array([px, below, 0.5]), hi + np.array([px, above, 0.5])])


#: The face framing takes the top this many cm of the head as well (:func:`framing_points`).
CROWN_CM = 1.5


def framing_points(model, framing: str) -> np.ndarray:
    """(N, 3) cm: the render vertices a ``face`` or ``shoulders`` camera fits.

    ``shoulders``: the head proper (:func:`head_vertices`); ``face``: the render vertices
    inside the face box of :func:`framing_bounds` across, from its bottom (under the chin)
    up, and the top :data:`CROWN_CM` of the head, so that no view cuts off the top of the
    head. Each at rest and at
    every corpus viseme (only the vertices that move are repeated). Kept per model.
    """
    return _cached_bounds(model, "points-" + framing, _framing_points)


def _framing_points(model, what: str) -> np.ndarray:
    framing = what.split("-", 1)[1]
    alphas = np.vstack([np.zeros((1, 6)), np.asarray(model.viseme_alpha, dtype=float)])
    verts = model.render_vertices(alphas)
    keep = head_vertices(model)
    if framing == "face":
        box = _cached_bounds(model, "face", _framing_bounds)
        rest = verts[0]
        face = keep & np.all((rest[:, [0, 2]] >= box[0, [0, 2]])
                             & (rest[:, [0, 2]] <= box[1, [0, 2]]), axis=1) \
            & (rest[:, 1] >= box[0, 1])
        # and the crown (the top 1.5 cm of the head), so no view cuts the top of the head
        crown = keep & (rest[:, 1] >= rest[keep, 1].max() - CROWN_CM)
        keep = face | crown if face.any() else keep
    # how far each vertex gets from its rest position, from the per-axis extremes (exactly
    # max |v - v0|: a subtraction rounds monotonically) rather than from every pose
    rest, lo, hi = verts[0], verts.min(axis=0), verts.max(axis=0)
    moves = np.maximum(hi - rest, rest - lo).max(axis=1) > 0.02
    return np.concatenate([verts[0, keep], verts[1:, keep & moves].reshape(-1, 3)])


def framing_camera(model, options: RenderOptions):
    """The :class:`~festvis.render.camera.Camera` of ``options.framing`` and view."""
    from .camera import fit_points_camera, shoulders_camera

    framing = options.framing
    if framing == "shoulders":
        box = model_bounds(model)
        return shoulders_camera(framing_points(model, framing), float(box[1, 0] - box[0, 0]),
                                options.view, options.size, share=SHOULDERS_HEAD_SHARE,
                                fov_y=options.fov_y, top_margin=SHOULDERS_TOP_MARGIN)
    if framing == "face":
        return fit_points_camera(framing_points(model, framing), options.view, options.size,
                                 fov_y=options.fov_y, margin=options.margin)
    return frame_camera(framing_bounds(model, framing), options.view, options.size,
                        fov_y=options.fov_y, margin=options.margin)


def model_bounds(model) -> np.ndarray:
    """(2, 3) min and max corner in cm of the head's render mesh over all corpus visemes.

    The head is :func:`head_vertices` (a mesh that goes on to the shoulders is cut at the
    top of the neck). Framing on these bounds keeps the camera fixed for the whole video and
    still shows the widest-open jaw. Computed once per model (see :func:`framing_bounds`).
    """
    return _cached_bounds(model, "model", lambda m, _: _model_bounds(m))


def _model_bounds(model) -> np.ndarray:
    alphas = np.vstack([np.zeros((1, 6)), np.asarray(model.viseme_alpha, dtype=float)])
    verts = model.render_vertices(alphas)
    keep = head_vertices(model)
    # over the poses first (contiguous), then the head's vertices: the same extremes
    return np.array([verts.min(axis=0)[keep].min(axis=0), verts.max(axis=0)[keep].max(axis=0)])


#: How far (cm) below the chin (the ``menton`` landmark) the head framing reaches: the
#: top of the neck. A render mesh that goes on to the shoulders is cut there.
NECK_BELOW_CHIN = 3.0


def head_vertices(model, below_chin: float = NECK_BELOW_CHIN) -> np.ndarray:
    """(V,) bool: the render vertices of the head proper (not the shoulders below the neck).

    Those no lower than ``below_chin`` cm (default :data:`NECK_BELOW_CHIN`) under the chin
    at rest, for a model with a ``menton`` landmark whose mesh widens below that into
    shoulders (wider than the head); every vertex otherwise (a head that ends in a neck).
    """
    rest = model.render_vertices(np.zeros(6))
    landmarks = getattr(model, "landmarks", {}) or {}
    if "menton" not in landmarks:
        return np.ones(len(rest), dtype=bool)
    chin = float(model.points(np.zeros(6))[landmarks["menton"], 1])
    keep = rest[:, 1] >= chin - below_chin
    if not keep.any() or keep.all():
        return np.ones(len(rest), dtype=bool)
    shoulders = np.abs(rest[~keep, 0]).max() > np.abs(rest[keep, 0]).max()
    return keep if shoulders else np.ones(len(rest), dtype=bool)


#: model -> {(what, viseme parameters as bytes): (2, 3) bounds}; weak, so a model that is
#: no longer used takes its entries with it
_BOUNDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _cached_bounds(model, what: str, compute) -> np.ndarray:
    """``compute(model, what)``, kept per model object
    (:func:`~festvis.render.reuse.kept_per_model`).

    A changed model is a new object (``dataclasses.replace``) and gets its own entry. The
    viseme parameters, which decide the box and are a few hundred bytes, are part of the
    key as well, so even an array edited in place is not framed by a stale box. Each call
    returns a fresh copy.
    """
    try:
        key = (what, np.asarray(model.viseme_alpha, dtype=float).tobytes())
    except AttributeError:
        return compute(model, what)

    def frozen() -> np.ndarray:
        bounds = np.array(compute(model, what), dtype=float)
        bounds.flags.writeable = False
        return bounds

    # parameters edited again and again: only the latest 8 boxes of a model are kept
    return kept_per_model(_BOUNDS, model, key, frozen, keep=8).copy()


def model_scene(model, options: RenderOptions | None = None,
                pixel_format: str = "rgb24") -> Scene:
    """Build the :class:`Scene` for a model: its mesh, texture and a framed camera; its
    frames in ``pixel_format`` (:attr:`Scene.pixel_format`)."""
    options = options or RenderOptions()
    if options.antialias not in ANTIALIAS:
        raise UsageError(f"antialias must be one of {', '.join(ANTIALIAS)}, "
                         f"got {options.antialias!r}")
    if options.framing not in FRAMINGS:
        raise UsageError(f"unknown framing {options.framing!r}; expected one of: "
                         f"{', '.join(FRAMINGS)}")
    camera = framing_camera(model, options)
    samples = options.samples if options.antialias == "msaa" else 1
    # nearest first: the same triangles, fewer fragments shaded (see front_to_back)
    faces = front_to_back(model.faces, model.render_mean, camera.eye)
    return Scene(faces=faces, n_vertices=int(model.render_mean.shape[0]), camera=camera,
                 size=options.size, uv=model.uv, texture=model.texture,
                 background=options.background, samples=samples,
                 fxaa=options.antialias == "fxaa", shading=options.shading,
                 pixel_format=pixel_format)


def iter_frames(model, alpha: np.ndarray, options: RenderOptions | None = None, *,
                quiet: bool = True, desc: str = "rendering",
                processes: int | None = 1,
                blink: np.ndarray | None = None,
                pixel_format: str = "rgb24") -> Iterator[np.ndarray]:
    """Yield one (H, W, 3) uint8 frame per row of ``alpha`` (T, 6), or (T, n_channels)
    with the tongue channels of a model with a tongue rig (six: a neutral tongue).

    ``pixel_format="yuv420p"``: the frames as the video encoder takes them instead
    ((H * 3 // 2, W), :mod:`festvis.render.yuv`).

    ``processes``: rendering processes, this one included (see
    :mod:`festvis.render.parallel`); ``None`` chooses from the number of frames and
    cores. The frames are the same bytes for any number. ``blink``: (T,) lid closure per
    frame, 0..1 (:func:`festvis.render.blinks.frame_weights`; ignored for a model without
    MakeHuman's lids).
    """
    alpha = model_channels(model, alpha)
    options = options or RenderOptions()
    # the helpers start first: their interpreters get ready while the job is made here
    team = _start_team(helper_count(len(alpha), processes), options, pixel_format)
    try:
        job = _frame_job(model, alpha, options, blink, pixel_format)
    except BaseException:
        if team is not None:
            team.close()
        raise
    frames = _serial_frames(job) if team is None else parallel_frames(job, team)
    yield from progress(frames, total=len(alpha), desc=desc, quiet=quiet, unit="frame")


def _start_team(helpers: int, options: RenderOptions, pixel_format: str):
    """The started helpers (:func:`~festvis.render.parallel.start_helpers`) for frames of
    ``options.size`` in ``pixel_format``, or None for none (also for settings that are not
    valid: :func:`_frame_job` then says what is wrong)."""
    if not helpers:
        return None
    try:
        shape = frame_shape(options.size, pixel_format)
    except (TypeError, ValueError):
        return None
    return start_helpers(helpers, shape)


def _frame_job(model, alpha: np.ndarray, options: RenderOptions, blink: np.ndarray | None,
               pixel_format: str) -> FrameJob:
    """What any process needs to draw the frames of ``alpha`` (model channels)."""
    basis = np.asarray(getattr(model, "channel_basis", model.render_basis))
    lids = None if blink is None else blink_basis(model)
    if lids is not None:  # the blink as one more channel (its weight, its displacement)
        basis = np.concatenate([basis, lids[None]])
        alpha = np.hstack([alpha, np.asarray(blink, dtype=float).reshape(-1, 1)])
        normals = _blinking_normals(model, basis)
    else:
        normals = mesh_normals(model)
    return FrameJob(scene=_job_scene(model, options, pixel_format, basis, lids is not None),
                    backend=options.backend, mean=np.asarray(model.render_mean), basis=basis,
                    normals=normals, alpha=alpha)


def _job_scene(model, options: RenderOptions, pixel_format: str, basis: np.ndarray,
               blinking: bool) -> Scene:
    """The scene of a video of ``model`` (:func:`model_scene`), its triangles that no
    channel of ``basis`` moves first, then those only the blinks move (the lids, the
    last channel where ``blinking``): a renderer draws them once (:func:`fixed_first
    <festvis.render.scene.fixed_first>`, :attr:`Scene.fixed_faces`).

    In a batch (:func:`festvis.render.reuse.sharing`) the scene is kept per model and
    look, with the viseme parameters, which frame the camera, in the key (as
    :func:`_cached_bounds` keeps its boxes): the items' videos then have the very same
    scene, framed and ordered once, and the renderer of one goes on with the next.
    """
    def make() -> Scene:
        scene = model_scene(model, options, pixel_format)
        return (with_fixed_first(scene, basis[:-1], basis[-1:]) if blinking else
                with_fixed_first(scene, basis))

    try:
        framing = np.asarray(model.viseme_alpha, dtype=float).tobytes()
    except AttributeError:
        return make()
    return kept_scene(model, (options, pixel_format, blinking, framing), make)


def _serial_frames(job: FrameJob) -> Iterator[np.ndarray]:
    """Every frame of ``job``, drawn in this process, :data:`CHUNK_FRAMES` at a time (by
    the renderer of the last video of its scene where it is idle)."""
    with pooled_renderer(job.scene, job.backend) as renderer:
        for start in range(0, job.n_frames, CHUNK_FRAMES):
            yield from render_frames(job, renderer,
                                     range(start, min(job.n_frames, start + CHUNK_FRAMES)))


_BLINK_NORMALS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _blinking_normals(model, basis: np.ndarray) -> LinearMeshNormals:
    """:func:`mesh_normals` with the blink channel (built once per model)."""
    try:
        return _BLINK_NORMALS[model]
    except (KeyError, TypeError):
        pass
    normals = LinearMeshNormals(model.faces, model.render_mean, basis)
    with contextlib.suppress(TypeError):
        _BLINK_NORMALS[model] = normals
    return normals


def model_channels(model, alpha: np.ndarray) -> np.ndarray:
    """``alpha`` (T, 6) or (T, n_channels) as the (T, n_channels) the model's mesh follows:
    six parameters get the neutral tongue (zero tongue channels) on a model with a rig."""
    alpha = np.asarray(alpha, dtype=float)
    n = int(getattr(model, "n_channels", 6))
    if alpha.ndim != 2 or alpha.shape[1] not in (6, n):
        raise UsageError(f"alpha must be a (T, 6) array, got shape {alpha.shape}")
    if alpha.shape[1] < n:
        alpha = np.hstack([alpha, np.zeros((len(alpha), n - alpha.shape[1]))])
    return alpha


_NORMALS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def mesh_normals(model) -> LinearMeshNormals:
    """The model's per-frame normals as a quadratic form in alpha (built once per model)."""
    try:
        return _NORMALS[model]
    except (KeyError, TypeError):
        pass
    normals = LinearMeshNormals(model.faces, model.render_mean,
                                getattr(model, "channel_basis", model.render_basis))
    with contextlib.suppress(TypeError):  # not weak-referenceable: no cache
        _NORMALS[model] = normals
    return normals


def fit_frames(alpha: np.ndarray, n_frames: int) -> np.ndarray:
    """Return ``alpha`` with exactly ``n_frames`` rows: cut, or extended holding the last row."""
    alpha = np.asarray(alpha, dtype=float)
    if len(alpha) == 0:
        return np.zeros((n_frames, 6))
    if len(alpha) >= n_frames:
        return alpha[:n_frames]
    return np.vstack([alpha, np.repeat(alpha[-1:], n_frames - len(alpha), axis=0)])


def matte(on_black: np.ndarray, on_white: np.ndarray) -> np.ndarray:
    """RGBA from the same frame rendered over black and over white (difference matting).

    Over black a pixel is ``a * C``, over white ``a * C + (1 - a) * 255``, so
    ``a = 1 - (white - black) / 255`` and ``C = black / a``: exact where coverage blends
    linearly with the background (``--antialias msaa`` or ``none``), within a few levels
    on FXAA's edges (its edge pass sees another contrast over black than over white),
    and with no key colour to spill into the lips.
    """
    black = on_black.astype(np.float64)
    white = on_white.astype(np.float64)
    alpha = 1.0 - np.clip((white - black).mean(axis=2), 0.0, 255.0) / 255.0
    colour = np.where(alpha[..., None] > 1e-6, black / np.maximum(alpha[..., None], 1e-6), 0)
    rgba = np.concatenate([np.clip(colour, 0, 255), alpha[..., None] * 255.0], axis=2)
    return np.round(rgba).astype(np.uint8)


def iter_rgba_frames(model, alpha: np.ndarray, options: RenderOptions, *, quiet: bool = False,
                     blink: np.ndarray | None = None):
    r"""(H, W, 4) frames with a transparent background: each frame drawn over black and
    over white and :func:`matte`\ d (twice the rendering time)."""
    black = replace(options, background=(0.0, 0.0, 0.0), transparent=False)
    white = replace(options, background=(1.0, 1.0, 1.0), transparent=False)
    over_black = list(iter_frames(model, alpha, black, quiet=True, blink=blink))
    for k, frame in enumerate(iter_frames(model, alpha, white, quiet=quiet, blink=blink)):
        yield matte(over_black[k], frame)


def _check_transparent(options: RenderOptions, kind: str, out: str | os.PathLike[str]) -> None:
    """Refuse a transparent background for an output that cannot hold alpha."""
    if options.transparent and not (kind == "png" or Path(out).suffix.lower() == ".webm"):
        from ..errors import UsageError

        raise UsageError(f"a transparent background needs PNG frames (a directory) or a .webm "
                         f"video (VP9 with alpha), not {Path(out).name}")


def _cut(frames_alpha: np.ndarray, decoded: Audio | None, timeline: Timeline, start: float,
         end: float | None, notes: list[str]) -> tuple[np.ndarray, Audio | None, Timeline]:
    """The frames, audio and timeline of the time range ``start`` .. ``end`` (s) only.

    The frames are those of :func:`~festvis.render.video.cut_range`; the audio is cut to
    the sample under them; the new timeline starts at the cut. A note saying what was cut
    is appended to ``notes``.
    """
    end_of_whole = timeline.duration
    k0, k1 = cut_range(timeline, start, end)
    frames_alpha = frames_alpha[k0:k1]
    t0, t1 = k0 / timeline.fps, k1 / timeline.fps
    if decoded is not None:
        s0, s1 = round(t0 * decoded.rate), round(t1 * decoded.rate)
        decoded = Audio(np.ascontiguousarray(decoded.samples[s0:s1]), decoded.rate)
    timeline = Timeline(fps=timeline.fps, n_frames=k1 - k0,
                        segments_end=max(0.0, min(timeline.segments_end, t1) - t0),
                        audio_duration=None if decoded is None else decoded.duration)
    notes.append(f"time range {t0:.3f} .. {t1:.3f} s of {end_of_whole:.3f} s: frames "
                 f"{k0} .. {k1 - 1}")
    return frames_alpha, decoded, timeline


def _frame_rows(alpha: np.ndarray, options: RenderOptions, timeline: Timeline,
                decoded: Audio | None, start: float, end: float | None, notes: list[str]):
    """(frame parameters, blink weights or None, audio, timeline) of the frames to draw.

    The blinks are those of the whole timeline (:func:`festvis.render.blinks.frame_weights`),
    cut with the frames, so ``--start``/``--end`` show the blinks the whole video has.
    """
    frames_alpha = fit_frames(alpha, timeline.n_frames)
    blink = None
    if options.blinks:  # carried through the cut as a last column
        blink = frame_weights(timeline.n_frames, timeline.fps, options.blink_seed)
        frames_alpha = np.hstack([frames_alpha, blink[:, None]])
    if start or end is not None:
        frames_alpha, decoded, timeline = _cut(frames_alpha, decoded, timeline, start, end,
                                               notes)
    if blink is not None:
        frames_alpha, blink = frames_alpha[:, :-1], frames_alpha[:, -1]
    return frames_alpha, blink, decoded, timeline


def render_animation(model, alpha: np.ndarray, fps: float, out: str | os.PathLike[str], *,
                     segments_end: float | None = None,
                     audio: str | os.PathLike[str] | Audio | None = None,
                     options: RenderOptions | None = None,
                     encoder: EncoderSettings | None = None,
                     quiet: bool = False, start: float = 0.0,
                     end: float | None = None, overlap: bool = True,
                     processes: int | None = None,
                     pixel_format: str | None = None) -> RenderResult:
    """Render parameter frames ``alpha`` (T, 6) at ``fps`` to ``out``, with ``audio``.

    Parameters
    ----------
    model
        An :class:`~festvis.model.ArticulatoryModel`.
    alpha
        (T, 6) parameters, or (T, n_channels) with the tongue channels
        (:meth:`festvis.curves.Curves.channels`); row k is the frame at time k / fps.
    fps
        Frames per second.
    out
        Video file, GIF or directory for PNG frames.
    segments_end
        End of the segmentation in seconds (default: ``T / fps``).
    audio
        Sound file (or decoded audio) for the soundtrack of a video.
    options, encoder
        Look of the frames and H.264 settings.
    quiet
        No progress bar.
    start, end
        Render only the times ``start`` .. ``end`` seconds (``--start``/``--end``, as
        ffmpeg's ``-ss``/``-to``): the frames of :func:`~festvis.render.video.cut_range`
        and the audio under them, to the sample; the timeline is the cut's.
    overlap
        Encode on a writer thread while the next frames render (the default; see
        :class:`~festvis.render.video.FrameWriter`); ``False`` is the serial pipeline,
        kept for the benchmark. The same bytes either way.
    processes
        Rendering processes, this one included (:mod:`festvis.render.parallel`):
        ``None`` (the default) uses one per core for a video of 10 s or more and this
        process alone for a shorter one; 1 never starts another. This process then
        draws on its own thread (``LP_NUM_THREADS=0``, unless the environment sets it),
        as the helpers do: the processes use the cores. The same bytes for any number.
    pixel_format
        The frames handed to the writer: ``None`` (the default) chooses
        (:func:`encoder_pixel_format`: yuv420p converted on the GPU for a video where the
        backend can), ``"rgb24"`` has ffmpeg convert them (the pipeline before issue 16,
        kept for the benchmark).

    Returns
    -------
    RenderResult
        The path written, its kind, the timeline and notes (length mismatch ...).
        A mismatch of more than one frame between audio and segments is also issued
        as a :class:`~festvis.render.video.TimelineWarning`.
    """
    from threadpoolctl import threadpool_limits

    options = options or RenderOptions()
    kind = output_kind(out)
    notes: list[str] = []
    _check_transparent(options, kind, out)
    # one BLAS thread: the renderers and the encoder use the cores, and OpenBLAS's
    # threads spin for a while after each product (the set-up's few cost 0.3 s of CPU)
    with threadpool_limits(limits=1, user_api="blas"):
        seg_end = len(alpha) / fps if segments_end is None else float(segments_end)
        decoded, timeline = _sound_and_timeline(audio, kind, seg_end, fps, notes)
        frames_alpha, blink, decoded, timeline = _frame_rows(alpha, options, timeline,
                                                             decoded, start, end, notes)
        pixel_format = pixel_format or encoder_pixel_format(options, kind)
        frames = _video_frames(model, frames_alpha, options, quiet, processes, blink,
                               pixel_format)
        with FrameWriter(out, fps=timeline.fps, size=options.size, audio=decoded, kind=kind,
                         n_frames=timeline.n_frames, encoder=encoder, overlap=overlap,
                         alpha=options.transparent, pixel_format=pixel_format) as writer:
            for frame in frames:
                writer.append(frame, copy=False)  # a fresh array of the renderer's
    notes.extend(n for n in writer.notes if n not in notes)
    return RenderResult(path=Path(out), kind=kind, timeline=timeline, notes=notes)


def _sound_and_timeline(audio, kind: str, segments_end: float, fps: float,
                        notes: list[str]) -> tuple[Audio | None, Timeline]:
    """The decoded soundtrack of a video (None for other outputs, with a note) and the
    timeline of segments against it; a mismatch is noted and warned about."""
    decoded = None
    if audio is not None:
        if kind == "video":
            decoded = audio if isinstance(audio, Audio) else read_audio(audio)
        else:
            notes.append(f"{kind.upper()} output has no sound; the audio is not written")
    timeline = plan_timeline(segments_end, fps, None if decoded is None else decoded.duration)
    message = timeline.describe_mismatch()
    if message:
        notes.append(message)
        warnings.warn(message, TimelineWarning, stacklevel=3)
    return decoded, timeline


def encoder_pixel_format(options: RenderOptions, kind: str) -> str:
    """The pixel format the frames of a ``kind`` output are rendered in: ``"yuv420p"``
    for a video without alpha where the backend converts on the GPU (ffmpeg then only
    encodes: 1.3 ms less CPU a frame at 640x480, see :mod:`festvis.render.yuv`), else
    ``"rgb24"``."""
    if kind != "video" or options.transparent:
        return "rgb24"
    native = backend_class(options.backend).native_formats(options.size)
    return "yuv420p" if "yuv420p" in native else "rgb24"


def _video_frames(model, alpha: np.ndarray, options: RenderOptions, quiet: bool,
                  processes: int | None, blink: np.ndarray | None = None,
                  pixel_format: str = "rgb24") -> Iterator[np.ndarray]:
    """The frames of :func:`render_animation`: RGBA ones drawn twice for a transparent
    background, else in ``pixel_format``, by helper processes too for a long video (then
    on one raster thread each)."""
    if options.transparent:
        return iter_rgba_frames(model, alpha, options, quiet=quiet, blink=blink)
    helpers = helper_count(len(alpha), processes)  # decided once (it samples the load)
    if helpers:
        one_raster_thread()
    return iter_frames(model, alpha, options, quiet=quiet, processes=helpers + 1,
                       blink=blink, pixel_format=pixel_format)


def render_curves(curves, model, out: str | os.PathLike[str], *,
                  audio: str | os.PathLike[str] | Audio | None = None, view: str = "front",
                  size: tuple[int, int] = (640, 480), backend: str = DEFAULT_BACKEND,
                  background: tuple[float, float, float] = DEFAULT_BACKGROUND,
                  antialias: str = "fxaa", samples: int = 4,
                  encoder: EncoderSettings | None = None, quiet: bool = False,
                  processes: int | None = None, blinks: bool = True) -> RenderResult:
    """Render :class:`~festvis.curves.Curves` to a video (or GIF / PNG frames).

    The audio defaults to the utterance's own (``curves.utterance.audio``), if any.
    See :func:`render_animation` for the timeline and the result.
    """
    utt = getattr(curves, "utterance", None)
    if audio is None and utt is not None and getattr(utt, "audio", None) is not None:
        audio = utt.audio
    segments_end = None if utt is None else float(utt.end)
    options = RenderOptions(view=view, size=tuple(size), background=tuple(background),
                            backend=backend, antialias=antialias, samples=samples,
                            blinks=blinks)
    return render_animation(model, np.asarray(curves.channels(model)), float(curves.fps), out,
                            segments_end=segments_end, audio=audio, options=options,
                            encoder=encoder, quiet=quiet, processes=processes)


def render_still(model, alpha: np.ndarray | None = None,
                 options: RenderOptions | None = None) -> np.ndarray:
    """Render one frame of ``model`` at parameters ``alpha`` (6,) (default: the rest viseme)."""
    if alpha is None:
        alpha = model.alpha_of("_") if model.has_viseme("_") else np.zeros(6)
    a = np.asarray(alpha, dtype=float).reshape(1, -1)
    return next(iter_frames(model, a, options, quiet=True))
