"""Running items: in this process, on a pool of local processes, or on a Dask cluster.

All three call the same worker function, :func:`work`, which never raises: it
returns ``("made", record)`` or ``("failed", reason)``, so one failing item cannot
stop the others. The local pool uses the ``spawn`` start method (no OpenGL or
thread state inherited from the parent through ``fork``). A worker process that
dies (a crash in a native library) breaks the pool; the items that were in flight
are then retried one at a time, each in a fresh process, so the culprit is found
and the others are made.

Dask workers write straight into the output directory, which must therefore be a
path they can all reach (one machine, or a shared file system).

Every item is made with one BLAS thread (:func:`pin_blas_threads`): OpenBLAS gives
bitwise different matrix products with different thread counts, so without this the
same item rendered in the main process, in a pool worker and on a Dask worker would
differ in a few pixels.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from ..errors import FestvisError, ToolError, UsageError
from ..progress import progress
from .config import ItemConfig
from .layout import hold_worker_lock

#: ``(config, status, payload)``: status ``"made"`` with an ItemRecord dict, or
#: ``"failed"`` with the reason.
Callback = Callable[[ItemConfig, str, Any], None]

_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


_pinned = False


def pin_blas_threads() -> None:
    """Limit the BLAS libraries of this process to one thread, for good (threadpoolctl).

    Not undone afterwards: in a threaded worker (Dask) a restore by one item would
    change the thread count under another item still running.
    """
    global _pinned
    if _pinned:
        return
    for name in _THREAD_VARIABLES:  # for libraries loaded later
        os.environ[name] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a dependency; without it only new processes
        pass
    else:
        threadpool_limits(limits=1, user_api="blas")
    _pinned = True


def work(config: ItemConfig, outdir: str, debug: bool = False) -> tuple[str, Any]:
    """Make one item; return ``("made", record dict)`` or ``("failed", reason)``.

    A :class:`FestvisError` gives its one-line message; any other exception is a
    bug and is reported as an internal error (with the traceback when ``debug``).
    The process's BLAS is pinned to one thread first (see the module docstring).
    """
    import numpy  # noqa: F401 - load OpenBLAS so that the limit reaches it

    from ..fileio import command_scope
    from .item import make_item

    pin_blas_threads()
    try:
        with command_scope():  # an item's outputs never overwrite its inputs
            return "made", make_item(config, outdir).to_dict()
    except FestvisError as exc:
        return "failed", str(exc)
    except OSError as exc:  # disk full, permissions: the environment, not a bug
        where = f"{exc.filename}: " if exc.filename else ""
        return "failed", f"cannot write the outputs: {where}{exc.strerror or exc}"
    except Exception as exc:  # a bug: report it, keep the batch going
        reason = f"internal error: {type(exc).__name__}: {exc}".replace("\n", " ")
        if debug:
            reason += "\n" + traceback.format_exc()
        return "failed", reason


def _init_worker(outdir: str | None = None, parent: int | None = None) -> None:
    """Start each worker process: one BLAS thread and llvmpipe drawing on the worker's
    own thread (the pool provides the parallelism; llvmpipe's raster threads would only
    add their hand-over cost), tied to the life of the batch process ``parent``, holding
    ``outdir``'s worker lock."""
    from ..render.parallel import one_raster_thread
    from ..render.reuse import share_for_good

    for name in _THREAD_VARIABLES:
        os.environ[name] = "1"
    one_raster_thread()
    share_for_good()  # the items' videos share their scene and renderer
    if parent is not None:
        die_with_parent(parent)
    if outdir is not None:
        hold_worker_lock(Path(outdir))


def _parent_gone(*_: object) -> None:
    """The batch process died: remove this worker's temporaries and stop at once."""
    from ..fileio import remove_my_temporaries

    try:
        remove_my_temporaries()
    finally:
        os._exit(1)


def die_with_parent(parent: int, poll_s: float = 0.5) -> None:
    """Make this process stop (cleaning up its temporaries) when process ``parent`` dies.

    On Linux the kernel sends SIGTERM at the parent's death (``prctl(PR_SET_PDEATHSIG)``,
    through ctypes); everywhere, a daemon thread also checks every ``poll_s`` seconds
    whether the parent is still this process's parent (an orphan is re-parented), the
    fallback where prctl is missing or the signal was lost.
    """
    import signal
    import sys
    import threading
    import time

    signal.signal(signal.SIGTERM, _parent_gone)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            pr_set_pdeathsig = 1
            libc.prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the thread remains
            pass
    if os.getppid() != parent:  # it died before the signal was armed
        _parent_gone()

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                _parent_gone()

    threading.Thread(target=watch, name="festvis-parent-watch", daemon=True).start()


def _bar(futures: Iterable[Future], total: int, quiet: bool) -> Iterable[Future]:
    return progress(as_completed(list(futures)), total=total, desc="batch", quiet=quiet,
                    unit="item")


def run_serial(configs: list[ItemConfig], outdir: Path, on_result: Callback, *,
               quiet: bool = False, debug: bool = False) -> None:
    """Make the items one after the other in this process.

    This process's BLAS stays limited to one thread afterwards (see :func:`work`). The
    items' videos share their scene and renderer (:func:`festvis.render.reuse.sharing`),
    which are released at the end, as is the espeak-ng server the items started
    (:mod:`festvis.tts._espeak_server`), as a pool's workers end theirs when they exit.
    """
    from ..render.reuse import sharing
    from ..tts import _espeak_server

    try:
        with sharing():
            for config in progress(configs, total=len(configs), desc="batch", quiet=quiet,
                                   unit="item"):
                on_result(config, *work(config, str(outdir), debug))
    finally:
        _espeak_server.stop()


def _pool(jobs: int, outdir: Path | None = None) -> ProcessPoolExecutor:
    import multiprocessing

    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker,
                               initargs=(None if outdir is None else str(outdir), os.getpid()))


def run_local(configs: list[ItemConfig], outdir: Path, on_result: Callback, *, jobs: int,
              quiet: bool = False, debug: bool = False) -> None:
    """Make the items on ``jobs`` local worker processes (spawned), with a progress bar."""
    broken: list[ItemConfig] = []
    pool = _pool(jobs, outdir)
    try:
        futures = {pool.submit(work, c, str(outdir), debug): c for c in configs}
        for future in _bar(futures, len(futures), quiet):
            config = futures[future]
            try:
                on_result(config, *future.result())
            except BrokenProcessPool:
                broken.append(config)
    except BaseException:  # Ctrl-C: do not wait for the queued items
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    for config in broken:  # one at a time, each in a fresh process: find the one that crashes
        with _pool(1, outdir) as pool:
            try:
                on_result(config, *pool.submit(work, config, str(outdir), debug).result())
            except BrokenProcessPool:
                on_result(config, "failed", "the worker process died while making this item "
                          "(a crash in a native library?)")


def run_dask(configs: list[ItemConfig], outdir: Path, on_result: Callback, *, scheduler: str,
             quiet: bool = False, debug: bool = False, connect_timeout: float = 15.0) -> None:
    """Make the items on the Dask distributed cluster whose scheduler is at ``scheduler``.

    ``connect_timeout`` is how long to try to reach the scheduler, in seconds.

    Raises
    ------
    UsageError
        If Dask's ``distributed`` is not installed (``pip install 'festvis[dask]'``).
    ToolError
        If the scheduler cannot be reached.
    """
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise UsageError("--scheduler needs Dask: pip install 'festvis[dask]'") from None
    try:
        client = Client(scheduler, timeout=f"{connect_timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ToolError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    try:
        futures = [client.submit(work, c, str(outdir), debug, pure=False, retries=0,
                                 key=f"festvis-batch-{c.config_hash[:16]}-{i}")
                   for i, c in enumerate(configs)]
        by_key = {f.key: c for f, c in zip(futures, configs, strict=True)}
        for future in progress(dask_completed(futures, loop=client.loop), total=len(futures),
                               desc="batch",
                               quiet=quiet, unit="item"):
            config = by_key[future.key]
            try:
                on_result(config, *future.result())
            except Exception as exc:  # the worker died or the task was lost
                on_result(config, "failed", f"Dask: {type(exc).__name__}: {exc}")
    finally:
        client.close()
