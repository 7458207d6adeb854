"""One video's frames rendered on several processes: this one and spawned helpers.

Mesa's software rasterizer spends about a fifth of its CPU time handing work to its
own threads (llvmpipe's ``LP_NUM_THREADS``: 19.8 ms a frame with two raster threads,
17.1 ms with none, bundled head at 640x480 before issue 16's shader work), and
moderngl holds Python's lock in every call, so two GL contexts in one process cannot
draw at the same time. A long video is therefore
rendered by whole processes, each drawing on one thread: this process and ``helpers``
started as ``python -m festvis.render._helper`` (a fresh interpreter: no GL state
inherited through ``fork``, and unlike ``multiprocessing``'s spawn no re-import of the
caller's main script) claim chunks of :data:`CHUNK` frames in order from a counter in
shared memory (:class:`SharedFrames`), and the helpers hand their frames back through
it (:data:`SLOTS` frames each in flight; a line on a pipe says which). This process
yields every frame in order, its own as it draws them and the helpers' as they arrive,
so the writer sees one stream.

The helpers are started before the job is made (:func:`start_helpers`, then
:func:`parallel_frames`): a helper's interpreter and imports (0.2 s) overlap the job's
making here (the scene and the normals, 0.2 s in a fresh process), and it reads the job
once it is published. It then needs about 0.2 s more (EGL context, the texture's mipmaps,
shaders, its first frame) and claims frames only once it has drawn one; until then, and
for a short video (:func:`helper_count`), this process draws everything itself: no video
starts later than with one process. (Measured on the bundled head at 640x480 on 2 cores,
2026-12-17, from :func:`~festvis.render.animate.render_animation`'s call: the helper's
first frame after 0.45-0.52 s instead of 0.80 s when it was started after the job, this
process's own after 0.41-0.43 s instead of 0.56 s, the look at the idle cores no longer
being a 0.1 s sleep, :func:`idle_cores`.) A helper that dies or fails
only loses its claim: this process draws its frames instead (with a
:class:`RuntimeWarning`).

Every process computes a frame the same way (:func:`render_frames`: vertices with
``einsum``, which uses no BLAS threads, whose count changes the last bits of a matrix
product), so the frames are the same bytes whoever draws them.
"""

from __future__ import annotations

import contextlib
import fcntl
import mmap
import os
import pickle
import select
import struct
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .reuse import pooled_renderer
from .scene import LinearMeshNormals, Scene

#: Frames a process claims at a time.
CHUNK = 16
#: Frames on their way from the helpers to this process (shared-memory slots).
SLOTS = 2 * CHUNK
#: Videos with fewer frames are drawn by this process alone (10 s at 25 fps: a helper's
#: start takes about 0.45 s of the other core and a copy of every frame it draws, which a
#: shorter video would barely win back).
MIN_FRAMES = 250
#: At most this many helpers, whatever the number of cores.
MAX_HELPERS = 3
#: Chunks this process may draw ahead while it waits for a helper's frames.
AHEAD = 2
#: Seconds between checks that a helper whose frames are awaited is still alive.
POLL_S = 0.5


@dataclass(frozen=True)
class FrameJob:
    """What a process needs to draw any frame of a video.

    Attributes
    ----------
    scene
        The scene (mesh, texture, camera) of every frame.
    backend
        Renderer backend name.
    mean, basis
        Render mesh at rest (V, 3) and its displacement per parameter (K, V, 3), cm.
    normals
        The mesh's normals as a function of the parameters.
    alpha
        (T, K) parameters, one row per frame.
    """

    scene: Scene
    backend: str
    mean: np.ndarray
    basis: np.ndarray
    normals: LinearMeshNormals
    alpha: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.alpha)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_frames // CHUNK)

    def chunk(self, index: int) -> range:
        """The frames of chunk ``index``."""
        return range(index * CHUNK, min(self.n_frames, (index + 1) * CHUNK))


def cores() -> int:
    """The CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def helper_count(n_frames: int, processes: int | None = None) -> int:
    """How many helper processes to spawn for a video of ``n_frames``.

    ``processes`` is the number of rendering processes asked for (1: this one alone);
    ``None`` chooses: one per idle core (:func:`idle_cores`; at most :data:`MAX_HELPERS`
    helpers) for a video of at least :data:`MIN_FRAMES` frames, none for a shorter one.
    On a machine busy with other work the helpers only compete with it (measured on 2
    cores at a load of 6: 30 % slower than one process whose llvmpipe threads take their
    share), while on idle cores they keep both busy (one process with llvmpipe's threads
    keeps about 1.6 busy).
    """
    if processes is not None:
        return max(0, min(int(processes), MAX_HELPERS + 1) - 1)
    if n_frames < MIN_FRAMES:
        return 0
    return max(0, min(round(idle_cores()), MAX_HELPERS + 1) - 1)


def idle_cores(sample_s: float = 0.1) -> float:
    """How many of this machine's cores are idle now, from ``/proc/stat``: the busy time
    of all cores less this process's own since the last look (at least ``sample_s``
    seconds before, and at most :data:`FRESH_S`; the first is taken when this module is
    imported, which a command does well before it renders), or else over ``sample_s``
    seconds of sleep. A look back costs nothing: a sleep kept both cores idle at the start
    of every long video (0.1 s). Elsewhere than on Linux: the cores less the 1-minute load
    average."""
    import time

    global _LAST_LOOK
    try:
        now = _look()
        then = _LAST_LOOK
        age = now[0] - then[0]
        if not sample_s <= age <= FRESH_S:
            time.sleep(sample_s)
            then, now = now, _look()
    except (OSError, ValueError, IndexError):
        return max(0.0, cores() - os.getloadavg()[0])
    _LAST_LOOK = now
    return idle_between(then, now, os.cpu_count() or 1)


def idle_between(then: tuple, now: tuple, n_cores: int) -> float:
    """Idle cores of ``n_cores`` between two looks (:func:`_look`): the cores' busy ticks
    less this process's own, as a share of all ticks."""
    total = now[2] - then[2]
    if total <= 0:
        return 0.0
    others = max(0.0, (total - (now[1] - then[1])) - (now[3] - then[3]))
    return max(0.0, n_cores * (1.0 - others / total))


#: Seconds for which a look at the cores' times (:func:`idle_cores`) stays recent enough.
FRESH_S = 10.0


def _look() -> tuple[float, int, int, float]:
    """(monotonic s, idle + iowait ticks of all cores, all ticks but guests', this
    process's CPU ticks, its threads' included)."""
    import time

    with open("/proc/stat", encoding="ascii") as stat:
        values = [int(v) for v in stat.readline().split()[1:]]
    own = os.times()
    ticks = os.sysconf("SC_CLK_TCK")
    return (time.monotonic(), values[3] + values[4], sum(values[:8]),
            (own.user + own.system) * ticks)


try:
    _LAST_LOOK = _look()
except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
    _LAST_LOOK = (float("-inf"), 0, 0, 0.0)


def render_frames(job: FrameJob, renderer, frames: range) -> Iterator[np.ndarray]:
    """Yield the frames ``frames`` of ``job`` drawn by ``renderer``, in order."""
    block = job.alpha[frames.start:frames.stop]
    # einsum, not tensordot: no BLAS, so no thread count can change the bytes
    verts = job.mean + np.einsum("tk,kvc->tvc", block, job.basis)
    for a, v in zip(block, verts, strict=True):
        yield renderer.render(v, job.normals(a))


def one_raster_thread() -> None:
    """Make llvmpipe draw on the calling thread (``LP_NUM_THREADS=0``) unless the user
    chose a number; takes effect for GL contexts made afterwards in this process."""
    os.environ.setdefault("LP_NUM_THREADS", "0")


#: Bytes before the frame slots in the shared memory: the next chunk to claim (int64).
HEADER = 64
#: The claim counter once the helpers are stopped: beyond any job's chunks (a job may not
#: have been handed over yet), so nothing more is claimed.
STOPPED = 2 ** 62


class SharedFrames:
    """Memory shared by this process and its helpers: the claim counter and the helpers'
    frame slots (:data:`SLOTS` each), mapped by all, and after them the pickled job, which
    this process writes once it is made (:meth:`publish`) and a helper reads once
    (:meth:`job`): the helpers are started before the job is ready, so that their start
    overlaps its making. One anonymous file, whose descriptor the helpers inherit; claims
    are serialized by a POSIX record lock on it.
    """

    def __init__(self, helpers: int, shape: tuple[int, ...], fd: int | None = None) -> None:
        #: one frame's array shape (the scene's pixel format: RGB or yuv420p)
        self.shape = tuple(shape)
        self.frame_bytes = int(np.prod(self.shape))
        self.owner = fd is None
        self.job_offset = HEADER + helpers * SLOTS * self.frame_bytes
        if self.owner:
            self.fd = _anonymous_file()
            os.ftruncate(self.fd, self.job_offset)
        else:
            self.fd = fd
        self.map = mmap.mmap(self.fd, self.job_offset)
        if self.owner:
            self._set_counter(0)

    def publish(self, job: FrameJob) -> int:
        """Write ``job`` after the slots; returns its length in bytes (for :meth:`job`)."""
        blob = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
        os.pwrite(self.fd, blob, self.job_offset)
        return len(blob)

    def job(self, length: int) -> FrameJob:
        """The job :meth:`publish` wrote, ``length`` bytes."""
        blob = bytearray()
        while len(blob) < length:
            chunk = os.pread(self.fd, length - len(blob), self.job_offset + len(blob))
            if not chunk:
                raise EOFError("the render job is shorter than announced")
            blob += chunk
        return pickle.loads(blob)

    def slot(self, helper: int, slot: int) -> np.ndarray:
        """The frame buffer of ``slot`` of ``helper`` (shape :attr:`shape`)."""
        offset = HEADER + (helper * SLOTS + slot) * self.frame_bytes
        return np.frombuffer(self.map, dtype=np.uint8, count=self.frame_bytes,
                             offset=offset).reshape(self.shape)

    def _set_counter(self, value: int) -> None:
        self.map[0:8] = struct.pack("<q", value)

    def _counter(self) -> int:
        return struct.unpack("<q", self.map[0:8])[0]

    def claim(self, chunk: int | None = None, stop: int | None = None,
              limit: int | None = None) -> int:
        """Take the next chunk; with ``chunk``, only if it is that one; with ``limit``, only
        if it is below it. Returns the chunk taken, or -1.

        With ``stop``, the counter is set to ``stop`` (nothing more can be claimed).
        """
        fcntl.lockf(self.fd, fcntl.LOCK_EX)
        try:
            value = self._counter()
            if stop is not None:
                self._set_counter(stop)
                return -1
            if (chunk is not None and value != chunk) or (limit is not None and value >= limit):
                return -1
            self._set_counter(value + 1)
            return value
        finally:
            fcntl.lockf(self.fd, fcntl.LOCK_UN)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.map.close()
        if self.owner:
            with contextlib.suppress(OSError):
                os.close(self.fd)


def _anonymous_file() -> int:
    """A descriptor of a file in memory with no name (memfd), else an unlinked temporary."""
    if hasattr(os, "memfd_create"):
        return os.memfd_create("festvis-frames", 0)  # not close-on-exec: helpers inherit it
    fd, name = tempfile.mkstemp(prefix="festvis-frames-")
    os.unlink(name)
    os.set_inheritable(fd, True)
    return fd


class _Helper:
    """One helper process and the lines it writes: ``claim C``, ``frame K SLOT``,
    ``error TEXT``; this process writes it ``job LENGTH`` once the job is published, then
    the slots it may use again."""

    def __init__(self, shared: SharedFrames, index: int, helpers: int) -> None:
        import festvis

        env = dict(os.environ)
        root = str(Path(festvis.__file__).resolve().parents[1])  # this very festvis
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        env.setdefault("LP_NUM_THREADS", "0")
        for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env[name] = "1"  # the processes use the cores (no spinning BLAS threads)
        self.index = index
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "festvis.render._helper", str(shared.fd), str(index),
             str(helpers), ",".join(str(n) for n in shared.shape)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            pass_fds=(shared.fd,), env=env)
        self._buffer = b""
        self.dead = False

    def fileno(self) -> int:
        return self.proc.stdout.fileno()

    def read_lines(self) -> list[list[str]]:
        """The complete lines that can be read now (the caller knows it is readable)."""
        data = os.read(self.fileno(), 65536)
        if not data:
            self.dead = True
            return []
        self._buffer += data
        *lines, self._buffer = self._buffer.split(b"\n")
        return [line.decode("utf-8", "replace").split(" ", 2) for line in lines]

    def tell(self, line: str) -> None:
        """Write one line to the helper (a short one: the pipe never blocks on it)."""
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdin.write(f"{line}\n".encode())
            self.proc.stdin.flush()

    def release(self, slot: int) -> None:
        self.tell(str(slot))

    def stop(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdin.close()
        try:
            self.proc.wait(timeout=0.2)  # one still starting up is not waited for
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdout.close()


class _Team:
    """This process's view of its helpers: who claimed which chunk, which frames came.

    Made before the job (:meth:`start` hands it over), so that the helpers' start-up
    (interpreter, imports: about 0.2 s of the other core) overlaps the making of the job
    here instead of following it.
    """

    def __init__(self, count: int, shape: tuple[int, ...]) -> None:
        self.job: FrameJob | None = None
        self.shared = SharedFrames(count, shape)
        self.helpers: list[_Helper] = []
        try:
            for i in range(count):
                self.helpers.append(_Helper(self.shared, i, count))
        except BaseException:
            self.close()
            raise
        self.owner: dict[int, int] = {}  # chunk -> helper
        self.arrived: dict[int, tuple[int, int]] = {}  # frame -> (helper, slot)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.shared.shape

    def start(self, job: FrameJob) -> None:
        """Hand ``job`` (frames of :attr:`shape`) to the helpers."""
        self.job = job
        length = self.shared.publish(job)
        for helper in self.helpers:
            helper.tell(f"job {length}")

    def claim_for_me(self, chunk: int) -> bool:
        """Claim ``chunk`` for this process unless a helper already has."""
        return self.shared.claim(chunk) == chunk

    def _read(self, timeout: float) -> None:
        alive = [h for h in self.helpers if not h.dead]
        if not alive:
            return
        ready, _, _ = select.select(alive, [], [], timeout)
        for helper in ready:
            for words in helper.read_lines():
                if words[0] == "claim":
                    self.owner[int(words[1])] = helper.index
                elif words[0] == "frame":
                    self.arrived[int(words[1])] = (helper.index, int(words[2]))
                elif words[0] == "error":
                    helper.dead = True
                    warnings.warn(f"render helper {helper.index} failed "
                                  f"({' '.join(words[1:])}); the main process draws its "
                                  "frames", RuntimeWarning, stacklevel=4)

    def claim_next(self) -> int:
        """Claim the next chunk nobody has, for this process to draw ahead (-1: none)."""
        return self.shared.claim(limit=self.job.n_chunks)

    def frame(self, k: int, chunk: int, timeout: float) -> np.ndarray | bool | None:
        """Frame ``k`` (of ``chunk``) from its helper; None if that helper is gone, False
        if the frame has not come within ``timeout`` seconds."""
        if k not in self.arrived:
            helper = self.owner.get(chunk)
            gone = (self.helpers[helper].dead if helper is not None
                    else all(h.dead for h in self.helpers))
            if gone:
                return None
            self._read(timeout)
            if k not in self.arrived:
                return False
        helper, slot = self.arrived.pop(k)
        frame = self.shared.slot(helper, slot).copy()
        self.helpers[helper].release(slot)
        return frame

    def close(self) -> None:
        """Stop the helpers (none claims anything more) and reap them."""
        self.shared.claim(stop=STOPPED)
        for helper in self.helpers:
            helper.stop()
        self.shared.close()


def start_helpers(helpers: int, shape: tuple[int, ...]) -> _Team:
    """Start ``helpers`` processes for frames of ``shape``; :func:`parallel_frames` then
    hands them the job. Start them before making the job: they get ready meanwhile."""
    return _Team(helpers, shape)


def parallel_frames(job: FrameJob, team: _Team) -> Iterator[np.ndarray]:
    """Yield every frame of ``job`` in order, drawn here and by the helpers of ``team``
    (:func:`start_helpers`), which this closes.

    While a helper's frame is awaited, this process draws the next unclaimed chunk ahead
    (at most :data:`AHEAD` chunks kept), so that it is never idle while work is left.
    """
    try:
        if team.shape != tuple(job.scene.frame_shape):  # pragma: no cover - a caller's slip
            raise ValueError(f"the helpers were started for frames of {team.shape}, "
                             f"the job's are {job.scene.frame_shape}")
        team.start(job)
        with pooled_renderer(job.scene, job.backend) as renderer:
            ahead: dict[int, list[np.ndarray]] = {}  # chunk -> frames drawn ahead here
            for chunk in range(job.n_chunks):
                if chunk in ahead:
                    yield from ahead.pop(chunk)
                elif team.claim_for_me(chunk):
                    yield from render_frames(job, renderer, job.chunk(chunk))
                else:
                    yield from _helper_chunk(team, job, renderer, chunk, ahead)
    finally:
        team.close()


def _helper_chunk(team: _Team, job: FrameJob, renderer, chunk: int,
                  ahead: dict[int, list[np.ndarray]]) -> Iterator[np.ndarray]:
    """The frames of a chunk a helper claimed, drawing ahead while they are awaited."""
    for k in job.chunk(chunk):
        if chunk in ahead:  # drawn here after all (claimed while it was awaited)
            yield from ahead.pop(chunk)[k - job.chunk(chunk).start:]
            return
        while True:
            can_draw = len(ahead) < AHEAD
            frame = team.frame(k, chunk, 0.0 if can_draw else POLL_S)
            if frame is not False:
                break
            extra = team.claim_next() if can_draw else -1
            if extra >= 0:
                ahead[extra] = list(render_frames(job, renderer, job.chunk(extra)))
                if extra == chunk:
                    break
            elif can_draw:  # nothing left to draw ahead: wait for the helper
                frame = team.frame(k, chunk, POLL_S)
                if frame is not False:
                    break
        if chunk in ahead:
            yield from ahead.pop(chunk)[k - job.chunk(chunk).start:]
            return
        if frame is None:  # the helper died: draw it here
            frame = next(render_frames(job, renderer, range(k, k + 1)))
        yield frame
