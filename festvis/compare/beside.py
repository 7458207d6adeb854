"""A job run in a second process while this one goes on: the report's plots beside the video.

``festvis compare`` renders its video and draws its plots (matplotlib) at the same
time, on the two cores of a small machine. A thread would not do: the renderer
(moderngl) and matplotlib both hold Python's interpreter lock for most of their work,
so one would wait for the other. The second process is a fresh interpreter
(``python -c`` running :func:`_child_main`), never a fork: this process may hold an OpenGL
context and other threads, which a forked child must not inherit; and unlike
multiprocessing's "spawn" it does not import the caller's main script again, so a
script calling the library needs no ``if __name__ == "__main__"`` guard. The job
(a module-level function and plain-data arguments) goes to the child pickled on its
standard input, with this process's ``sys.path``; the result or the exception comes
back pickled on its standard output.

Usage::

    with Beside(preload=["matplotlib.figure"]) as job:   # starts, imports matplotlib
        compute_the_curves()
        job.submit(draw_plots, specs)                     # the job, pickled
        render_the_video()
        job.wait()                   # its result, or its exception raised here

A job can also be handed its input in parts: ``submit(fn, *args, more=True)`` starts it
(it may set itself up: a renderer, an encoder), ``send(obj)`` later gives it the rest,
which ``fn`` reads with :func:`receive` (``festvis compare``'s video process).

Leaving the block by an exception ends the job (the child is killed); what it wrote is
the caller's to remove (the report writes into a temporary directory).
"""

from __future__ import annotations

import contextlib
import pickle
import subprocess
import sys
from collections.abc import Callable, Sequence
from typing import Any


class Beside:
    """A second Python process for one job: started early, given the job later.

    The process starts at once and imports the modules in ``preload`` (matplotlib
    takes about half a second), then waits for :meth:`submit`; :meth:`wait` returns
    the job's result. The job, ``fn(*args)``, must be a module-level function with
    arguments that pickle. With ``enabled=False`` (or no Python executable to start)
    no process is started and the job runs in this process when :meth:`wait` is
    called, for when there is nothing to overlap it with.
    """

    def __init__(self, *, enabled: bool = True, preload: Sequence[str] = ()) -> None:
        self._job: tuple[Callable[..., Any], tuple] | None = None
        self._child: subprocess.Popen | None = None
        self._done = False
        if enabled and available():
            self._child = subprocess.Popen([sys.executable, "-c", _BOOT],
                                           stdin=subprocess.PIPE, stdout=subprocess.PIPE)
            self._send((list(sys.path), list(preload)))

    def _send(self, obj: Any) -> None:
        try:
            self._child.stdin.write(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))
            self._child.stdin.flush()
        except BrokenPipeError:  # the child is already gone: wait() says why
            pass

    def submit(self, fn: Callable[..., Any], *args: Any, more: bool = False) -> None:
        """Hand the job to the process (or keep it for :meth:`wait`).

        With ``more=True`` the job will get more input: objects handed over later with
        :meth:`send`, which the job reads, in the other process, with :func:`receive`
        (a job that sets itself up first and then waits for its data). Such a job needs
        the second process: it cannot run here.
        """
        if self._job is not None:
            raise RuntimeError("this process already has its job")
        if more and self._child is None:
            raise RuntimeError("a job that receives more input needs the second process")
        self._job = (fn, args)
        if self._child is not None:
            self._send(self._job)
            if not more:
                self._close_input()

    def send(self, obj: Any, *, last: bool = True) -> None:
        """Hand ``obj`` (pickled) to a job submitted with ``more=True``; ``last``: no more."""
        if self._job is None or self._child is None or self._child.stdin.closed:
            raise RuntimeError("no job here that takes more input")
        self._send(obj)
        if last:
            self._close_input()

    def _close_input(self) -> None:
        with contextlib.suppress(BrokenPipeError):
            self._child.stdin.close()

    def wait(self) -> Any:
        """The job's result; its exception, if it raised one, is raised here."""
        if self._job is None:
            raise RuntimeError("no job was submitted")
        if self._done:
            raise RuntimeError("the job's result was already taken")
        self._done = True
        fn, args = self._job
        if self._child is None:
            return fn(*args)
        reply = self._child.stdout.read()
        self._child.stdout.close()
        code = self._child.wait()
        try:
            status, value = pickle.loads(reply)
        except Exception:
            raise RuntimeError(f"the background job ({fn.__qualname__}) ended with exit "
                               f"status {code} and no result") from None
        if status == "error":
            raise value
        return value

    def stop(self) -> None:
        """End the process if it still runs (after an error here, or with no job)."""
        if self._child is None:
            return
        if self._child.poll() is None:
            self._child.kill()
        self._child.wait()
        for pipe in (self._child.stdin, self._child.stdout):
            if not pipe.closed:
                with contextlib.suppress(OSError):
                    pipe.close()

    def __enter__(self) -> Beside:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or not self._done:
            self.stop()


#: The child's first lines: this process's sys.path (so that festvis and the job's
#: module import as here), then :func:`_child_main`.
_BOOT = ("import pickle, sys; sys.path[:], preload = pickle.load(sys.stdin.buffer); "
         "from festvis.compare.beside import _child_main; sys.exit(_child_main(preload))")


def receive() -> Any:
    """In the second process: the next object the parent handed over with :meth:`Beside.send`.

    Raises
    ------
    EOFError
        If the parent sends nothing more (it stopped, or sent its last object already).
    """
    return pickle.load(sys.stdin.buffer)


def available() -> bool:
    """Whether a second process can be started (a Python executable is known)."""
    return bool(sys.executable)


def _child_main(preload: Sequence[str] = ()) -> int:
    """The child's side: import ``preload``, read (fn, args), run, write ("ok"|"error", value)."""
    import importlib

    stdout = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever the job prints must not corrupt the reply
    for name in preload:
        with contextlib.suppress(ImportError):  # the job itself will say what is missing
            importlib.import_module(name)
    try:
        fn, args = pickle.load(sys.stdin.buffer)
    except EOFError:  # the parent stopped before handing over a job
        return 0
    try:
        message: tuple[str, Any] = ("ok", fn(*args))
    except BaseException as exc:  # every failure goes back to the parent, which raises it
        message = ("error", exc)
    try:
        reply = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # an exception or result that does not pickle
        reply = pickle.dumps(("error", RuntimeError(f"{message[0]}: {message[1]!r}")))
    stdout.write(reply)
    stdout.flush()
    return 0
