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


@dataclass
class _Tally:
    """The outcome of each manifest row, filled in as it becomes known.

    Shared by the sorting of the rows and by the executors' result callback (which may be
    called in any order), so both write into one list by manifest index.

    Attributes
    ----------
    outcomes
        One slot per manifest row (None until known).
    on_failure
        Called with ``(where, reason)`` as each row fails.
    debug
        Whether a failure's traceback is reported too.
    index_of
        Manifest index of each item id that was resolved.
    """

    outcomes: list[Outcome | None]
    on_failure: Callable[[str, str], None] | None
    debug: bool
    index_of: dict[str, int] = field(default_factory=dict)

    def fail(self, where: str, reason: str) -> None:
        """Report a failing row to ``on_failure`` (if any)."""
        if self.on_failure is not None:
            self.on_failure(where, reason)

    def on_result(self, config: ItemConfig, status: str, payload: Any) -> None:
        """Record an executor's result: ``"made"`` with a record dict, else a failure text."""
        i = self.index_of[config.id]
        if status == "made":
            self.outcomes[i] = Outcome(id=config.id, line=config.line, status="made",
                                       record=ItemRecord.from_dict(payload),
                                       extra=config.extra)
        else:
            self.outcomes[i] = Outcome(id=config.id, line=config.line, status="failed",
                                       reason=str(payload), extra=config.extra)
            self.fail(config.where, str(payload).splitlines()[0])
            if self.debug and "\n" in str(payload):
                self.fail(config.where, str(payload))


def _check_arguments(outdir: Path, jobs: int, lists: int) -> None:
    """Refuse an output directory that is a file, ``jobs < 1`` and ``lists < 0``."""
    if outdir.exists() and not outdir.is_dir():
        raise UsageError("the output directory is a file", file=outdir)
    if jobs < 1:
        raise UsageError(f"--jobs must be at least 1, got {jobs}")
    if lists < 0:
        raise UsageError(f"--lists must be 0 or more, got {lists}")


def _sort_entries(entries: list[ItemConfig | RowFailure], tally: _Tally, outdir: Path, *,
                  force: bool, check: bool) -> list[ItemConfig]:
    """Record the rows that failed to resolve, are up to date or (in a check) pending.

    Returns
    -------
    list of ItemConfig
        The items still to make, in manifest order (none in a check).
    """
    todo: list[ItemConfig] = []
    for i, entry in enumerate(entries):
        if isinstance(entry, RowFailure):
            tally.outcomes[i] = Outcome.failed(entry)
            tally.fail(entry.where, entry.reason)
            continue
        tally.index_of[entry.id] = i
        record = None if force else up_to_date(outdir, entry)
        if record is not None:
            tally.outcomes[i] = Outcome(id=entry.id, line=entry.line, status="up-to-date",
                                        record=record, extra=entry.extra)
        elif check:
            tally.outcomes[i] = Outcome(id=entry.id, line=entry.line, status="pending",
                                        extra=entry.extra)
        else:
            todo.append(entry)
    return todo


def _make(todo: list[ItemConfig], outdir: Path, on_result: Callable[[ItemConfig, str, Any], None],
          *, scheduler: str | None, jobs: int, quiet: bool, debug: bool) -> None:
    """Make ``todo`` on Dask (given a scheduler), on local processes, or in this process."""
    if scheduler:
        run_dask(todo, outdir, on_result, scheduler=scheduler, quiet=quiet, debug=debug)
    elif jobs > 1 and len(todo) > 1:
        run_local(todo, outdir, on_result, jobs=min(jobs, len(todo)), quiet=quiet,
                  debug=debug)
    else:
        run_serial(todo, outdir, on_result, quiet=quiet, debug=debug)


def run_batch(manifest_path: str | Path, outdir: str | Path, *, jobs: int = 1,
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
    _check_arguments(outdir, jobs, lists)
    report = BatchReport(outcomes=[], notes=list(manifest.notes))
    entries = resolve_manifest(manifest, outdir, defaults)
    tally = _Tally(outcomes=[None] * len(entries), on_failure=on_failure, debug=debug)
    lock = batch_lock(outdir) if not check else contextlib.nullcontext()
    with lock:
        if not check:
            report.removed_temporaries = remove_temporaries(outdir)
        todo = _sort_entries(entries, tally, outdir, force=force, check=check)
        if todo:
            _make(todo, outdir, tally.on_result, scheduler=scheduler, jobs=jobs, quiet=quiet,
                  debug=debug)
        report.outcomes = [o for o in tally.outcomes if o is not None]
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
