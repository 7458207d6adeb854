"""A whole batch: manifest in, stimuli, results manifest and presentation lists out.

:func:`run_batch` reads and resolves the manifest, skips the items whose outputs
are up to date, makes the others (here, on local processes or on Dask), and writes
``results.csv``/``results.json`` (and, on request, presentation lists). It holds a
lock on the output directory and first removes the temporaries a killed run left,
so a batch can always be resumed by running it again.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import UsageError
from .config import Defaults, ItemConfig, RowFailure, check_defaults, resolve_manifest
from .executors import run_dask, run_local, run_serial
from .layout import LISTS_DIR, batch_lock, remove_temporaries
from .lists import cell_of, presentation_lists, write_lists
from .manifest import read_manifest
from .record import ItemRecord, up_to_date
from .results import Outcome, write_results


@dataclass
class BatchReport:
    """What a batch did.

    Attributes
    ----------
    outcomes
        One per manifest row, in manifest order.
    results
        Paths of ``results.csv`` and ``results.json`` (empty for a check).
    lists
        Paths of the presentation lists written.
    removed_temporaries
        Half-written files of an earlier, killed run that were deleted.
    notes
        Things the user should know (manifest encoding, lists missing failed items).
    """

    outcomes: list[Outcome]
    results: list[Path] = field(default_factory=list)
    lists: list[Path] = field(default_factory=list)
    removed_temporaries: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def count(self, status: str) -> int:
        """Number of rows with ``status`` (``"made"``, ``"up-to-date"``, ``"failed"``,
        ``"pending"`` in a check)."""
        return sum(o.status == status for o in self.outcomes)

    @property
    def failed(self) -> list[Outcome]:
        """The failed rows."""
        return [o for o in self.outcomes if o.status == "failed"]

    def summary(self) -> str:
        """One line: how many rows were made, up to date, failed."""
        parts = [f"{self.count('made')} made", f"{self.count('up-to-date')} up to date"]
        if self.count("pending"):
            parts.append(f"{self.count('pending')} to make")
        parts.append(f"{self.count('failed')} failed")
        return f"{len(self.outcomes)} items: " + ", ".join(parts)


def default_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_batch(manifest_path: str | Path, outdir: str | Path, *, jobs: int = 1,  # noqa: C901 - split pending (issue 12), after issue 18's edits
              scheduler: str | None = None, force: bool = False, lists: int = 0,
              lists_seed: int = 0, defaults: Defaults | None = None, check: bool = False,
              quiet: bool = False, debug: bool = False,
              on_failure: Callable[[str, str], None] | None = None) -> BatchReport:
    """Make every stimulus of a manifest that is not already up to date.

    Parameters
    ----------
    manifest_path
        The manifest (CSV or JSON Lines); see :mod:`festvis.batch.manifest`.
    outdir
        Output directory (created if missing).
    jobs
        Local worker processes (1: in this process).
    scheduler
        Address of a Dask scheduler (``tcp://host:8786``); overrides ``jobs``.
    force
        Make every item again even if it is up to date.
    lists
        Number of counterbalanced presentation lists to write into ``OUTDIR/lists``.
    lists_seed
        Seed of the lists.
    defaults
        Values for empty manifest cells.
    check
        Only resolve the manifest and report what would be made; write nothing.
    quiet
        No progress bar.
    debug
        Add tracebacks to internal errors.
    on_failure
        Called with ``(where, reason)`` as each row fails, for reporting as it happens.

    Returns
    -------
    BatchReport
        The outcome of every row.

    Raises
    ------
    InputError
        If the manifest as a whole cannot be read (rows with problems fail on their own).
    UsageError
        If ``outdir`` is a file, another batch is writing into it, or a value of
        ``defaults`` is invalid (it would fail every row).
    """
    if defaults is not None:
        check_defaults(defaults)
    manifest = read_manifest(manifest_path)
    outdir = Path(outdir).absolute()
    if outdir.exists() and not outdir.is_dir():
        raise UsageError("the output directory is a file", file=outdir)
    if jobs < 1:
        raise UsageError(f"--jobs must be at least 1, got {jobs}")
    if lists < 0:
        raise UsageError(f"--lists must be 0 or more, got {lists}")
    report = BatchReport(outcomes=[], notes=list(manifest.notes))

    def fail(where: str, reason: str) -> None:
        if on_failure is not None:
            on_failure(where, reason)

    entries = resolve_manifest(manifest, outdir, defaults)
    outcomes: list[Outcome | None] = [None] * len(entries)
    index_of: dict[str, int] = {}
    todo: list[ItemConfig] = []
    lock = batch_lock(outdir) if not check else contextlib.nullcontext()
    with lock:
        if not check:
            report.removed_temporaries = remove_temporaries(outdir)
        for i, entry in enumerate(entries):
            if isinstance(entry, RowFailure):
                outcomes[i] = Outcome.failed(entry)
                fail(entry.where, entry.reason)
                continue
            index_of[entry.id] = i
            record = None if force else up_to_date(outdir, entry)
            if record is not None:
                outcomes[i] = Outcome(id=entry.id, line=entry.line, status="up-to-date",
                                      record=record, extra=entry.extra)
            elif check:
                outcomes[i] = Outcome(id=entry.id, line=entry.line, status="pending",
                                      extra=entry.extra)
            else:
                todo.append(entry)

        def on_result(config: ItemConfig, status: str, payload: Any) -> None:
            i = index_of[config.id]
            if status == "made":
                outcomes[i] = Outcome(id=config.id, line=config.line, status="made",
                                      record=ItemRecord.from_dict(payload), extra=config.extra)
            else:
                outcomes[i] = Outcome(id=config.id, line=config.line, status="failed",
                                      reason=str(payload), extra=config.extra)
                fail(config.where, str(payload).splitlines()[0])
                if debug and "\n" in str(payload):
                    fail(config.where, str(payload))

        if todo:
            if scheduler:
                run_dask(todo, outdir, on_result, scheduler=scheduler, quiet=quiet, debug=debug)
            elif jobs > 1 and len(todo) > 1:
                run_local(todo, outdir, on_result, jobs=min(jobs, len(todo)), quiet=quiet,
                          debug=debug)
            else:
                run_serial(todo, outdir, on_result, quiet=quiet, debug=debug)
        report.outcomes = [o for o in outcomes if o is not None]
        if check:
            return report
        report.results = list(write_results(outdir, report.outcomes, manifest))
        if lists:
            report.lists = _write_lists(outdir, report, lists, lists_seed)
    return report


def _write_lists(outdir: Path, report: BatchReport, k: int, seed: int) -> list[Path]:
    items = []
    for outcome in report.outcomes:
        if not outcome.ok or outcome.record is None:
            continue
        files = outcome.record.files
        items.append({"id": outcome.id, "cell": cell_of(outcome.record.params),
                      "video": files["video"].name if "video" in files else "",
                      "wav": files["wav"].name if "wav" in files else ""})
    if report.failed:
        report.notes.append(f"the presentation lists leave out the {len(report.failed)} "
                            "failed item(s); rerun after fixing them")
    return write_lists(outdir / LISTS_DIR, presentation_lists(items, k, seed), seed)
