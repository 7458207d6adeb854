"""The espeak-ng server of this process: a fresh process per synthesis, forked, not started.

:mod:`festvis.tts._espeak_lib` answers each synthesis in a process of its own, because
espeak-ng keeps state between syntheses. Starting an interpreter for each costs about
40 ms of CPU, more than the synthesis of a three-second sentence; in a batch of
hundreds of stimuli that is felt. So each festvis process starts one server
(``python -I -S _espeak_lib.py --serve``) on first use and keeps it; the server forks a
child for every request, which initializes espeak-ng and synthesizes as a new process
would (the same audio, to the sample: a test compares them), at about 12 ms of CPU.

The server ends when this process closes its standard input: at exit (also in a
``multiprocessing`` worker, which skips ``atexit``), at :func:`stop` (a batch calls it
when done), and when this process dies however it dies (the pipe closes), so a killed
batch worker leaves no server behind. A process forked from this one
(``multiprocessing`` with ``fork``) starts its own server rather than share the pipes.
Where there is no ``fork`` (Windows) or the server cannot be used, :func:`ask` returns
``None`` and the caller runs the one-shot worker.
"""

from __future__ import annotations

import atexit
import multiprocessing.util
import os
import selectors
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..errors import ToolError


class _Server:
    """One ``--serve`` process and the lock that keeps one request at a time on it."""

    def __init__(self) -> None:
        self.lock = threading.Lock()  # Dask workers synthesize in threads
        self.proc: subprocess.Popen | None = None
        self.owner = -1  # the pid that started ``proc``

    def _start(self) -> subprocess.Popen:
        from . import _espeak_lib

        cmd = [sys.executable, "-I", "-S", str(Path(_espeak_lib.__file__).resolve()),
               "--serve"]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, bufsize=0)
        self.owner = os.getpid()
        return self.proc

    def stop(self) -> None:
        """End the server (it exits at the end of its input; killed if it does not)."""
        proc, self.proc = self.proc, None
        if proc is None or self.owner != os.getpid():
            return
        try:
            proc.stdin.close()
            proc.wait(timeout=2.0)
        except (OSError, subprocess.TimeoutExpired):
            proc.kill()
            proc.wait()
        finally:
            proc.stdout.close()

    def ask(self, body: bytes, timeout: float) -> bytes | None:
        """The server's reply to ``body``; ``None`` if the server failed (it is then
        stopped, and started again on the next call).

        Raises
        ------
        ToolError
            If no reply came within ``timeout`` seconds (the server is stopped).
        """
        with self.lock:
            if self.proc is None or self.owner != os.getpid() or self.proc.poll() is not None:
                self.proc = None
                try:
                    self._start()
                except OSError:
                    return None
            proc = self.proc
            try:
                _write(proc.stdin, len(body).to_bytes(4, "big") + body)
                size = _read(proc.stdout, 8, timeout)
                answer = None if size is None else _read(proc.stdout, int.from_bytes(size, "big"),
                                                         timeout)
            except TimeoutError:
                self.stop()
                raise ToolError(f"espeak-ng took longer than {timeout:.0f} s") from None
            except OSError:
                answer = None
            if answer is None:
                self.stop()
            return answer


def _write(stream, data: bytes) -> None:
    """All of ``data`` into the unbuffered pipe ``stream``."""
    view = memoryview(data)
    while view:
        view = view[stream.write(view):]


def _read(stream, n: int, timeout: float) -> bytes | None:
    """``n`` bytes from the unbuffered pipe ``stream`` within ``timeout`` seconds; ``None``
    at its end. Raises TimeoutError."""
    deadline = time.monotonic() + timeout
    chunks: list[bytes] = []
    got = 0
    with selectors.DefaultSelector() as selector:
        selector.register(stream, selectors.EVENT_READ)
        while got < n:
            left = deadline - time.monotonic()
            if left <= 0 or not selector.select(left):
                raise TimeoutError
            chunk = os.read(stream.fileno(), min(n - got, 1 << 20))
            if not chunk:
                return None
            chunks.append(chunk)
            got += len(chunk)
    return b"".join(chunks)


_SERVER = _Server()
atexit.register(_SERVER.stop)
# multiprocessing's workers leave through os._exit, past atexit: its finalizers still run,
# so a pool worker waits for its server (whose CPU time then counts as the worker's)
multiprocessing.util.Finalize(None, _SERVER.stop, exitpriority=1)


def ask(body: bytes, timeout: float) -> bytes | None:
    """The reply of this process's espeak-ng server to the JSON request ``body`` (see
    :mod:`festvis.tts._espeak_lib`), or ``None`` where no server can answer (no
    ``fork``, or it failed: the caller then runs a one-shot worker).

    Raises
    ------
    ToolError
        If the synthesis took longer than ``timeout`` seconds.
    """
    if not hasattr(os, "fork"):  # pragma: no cover - Windows
        return None
    return _SERVER.ask(body, timeout)


def stop() -> None:
    """End this process's server (the next :func:`ask` starts a new one)."""
    with _SERVER.lock:
        _SERVER.stop()


__all__ = ["ask", "stop"]
