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

A helper needs about 1.5 s to start (imports, EGL context, shaders) and claims frames
only once it has drawn one; until then, and for a short video
(:func:`helper_count`), this process draws everything itself: no video starts later
than with one process. A helper that dies or fails only loses its claim: this process
draws its frames instead (with a :class:`RuntimeWarning`).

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

from .base import create_renderer
from .scene import LinearMeshNormals, Scene

#: Frames a process claims at a time.
CHUNK = 16
#: Frames on their way from the helpers to this process (shared-memory slots).
SLOTS = 2 * CHUNK
#: Videos with fewer frames are drawn by this process alone (10 s at 25 fps: a helper
#: starting takes about 1.5 s of one core, which a shorter video would not win back).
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
    """How many of this machine's cores are idle now: ``/proc/stat`` over ``sample_s``
    seconds (this process sleeps meanwhile, so its own earlier work does not count, as it
    would in the load average); elsewhere, the cores less the 1-minute load average."""
    import time

    def ticks() -> tuple[int, int]:
        with open("/proc/stat", encoding="ascii") as stat:
            values = [int(v) for v in stat.readline().split()[1:]]
        return values[3] + values[4], sum(values[:8])  # idle + iowait, all but guests

    try:
        idle0, total0 = ticks()
        time.sleep(sample_s)
        idle1, total1 = ticks()
    except (OSError, ValueError, IndexError):
        return max(0.0, cores() - os.getloadavg()[0])
    if total1 <= total0:
        return 0.0
    return (os.cpu_count() or 1) * (idle1 - idle0) / (total1 - total0)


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


class SharedFrames:
    """Memory shared by this process and its helpers: the claim counter, the helpers'
    frame slots (:data:`SLOTS` each) and the pickled job, in one anonymous file whose
    descriptor the helpers inherit. Claims are serialized by a POSIX record lock on it.
    """

    def __init__(self, job: FrameJob | None, helpers: int, fd: int | None = None,
                 shape: tuple[int, ...] | None = None) -> None:
        #: one frame's array shape (the scene's pixel format: RGB or yuv420p)
        self.shape = tuple(job.scene.frame_shape if job is not None else shape)
        self.frame_bytes = int(np.prod(self.shape))
        self.owner = fd is None
        blob = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL) if self.owner else b""
        self.job_offset = HEADER + helpers * SLOTS * self.frame_bytes
        if self.owner:
            self.fd = _anonymous_file()
            os.ftruncate(self.fd, self.job_offset + len(blob))
        else:
            self.fd = fd
        self.map = mmap.mmap(self.fd, os.fstat(self.fd).st_size)
        if self.owner:
            self.map[self.job_offset:self.job_offset + len(blob)] = blob
            self._set_counter(0)

    def job(self) -> FrameJob:
        return pickle.loads(self.map[self.job_offset:])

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
    ``error TEXT``; this process writes it the slots it may use again."""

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

    def release(self, slot: int) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdin.write(f"{slot}\n".encode())
            self.proc.stdin.flush()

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
    """This process's view of its helpers: who claimed which chunk, which frames came."""

    def __init__(self, job: FrameJob, count: int) -> None:
        self.job = job
        self.shared = SharedFrames(job, count)
        self.helpers: list[_Helper] = []
        try:
            for i in range(count):
                self.helpers.append(_Helper(self.shared, i, count))
        except BaseException:
            self.close()
            raise
        self.owner: dict[int, int] = {}  # chunk -> helper
        self.arrived: dict[int, tuple[int, int]] = {}  # frame -> (helper, slot)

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
        self.shared.claim(stop=self.job.n_chunks)
        for helper in self.helpers:
            helper.stop()
        self.shared.close()


def parallel_frames(job: FrameJob, helpers: int) -> Iterator[np.ndarray]:
    """Yield every frame of ``job`` in order, drawn here and by ``helpers`` processes.

    While a helper's frame is awaited, this process draws the next unclaimed chunk ahead
    (at most :data:`AHEAD` chunks kept), so that it is never idle while work is left.
    """
    team = _Team(job, helpers)
    ahead: dict[int, list[np.ndarray]] = {}  # chunk -> frames drawn ahead here
    try:
        with create_renderer(job.scene, job.backend) as renderer:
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
