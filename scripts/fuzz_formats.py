"""Fuzz every file format festvis reads, at length, and print the figures (issue 18).

For each format (TextGrid, .pho, xlabel, EST utterance, HTK, corpus TOML, landmark
JSON, model .npz, batch CSV and JSONL) it reads N generated inputs (the generators of
``tests/fuzz_harness.py``, seeded, so a run is repeatable) in a child process whose
address space is limited (``--memory-mb``), and prints per format: inputs read, how
many were accepted and refused (FestvisError), every other exception (a bug: there
must be none; the first of each kind is printed with its seed), the slowest input and
the child's peak resident memory.

    nice -n 15 python scripts/fuzz_formats.py --n 100000 --jobs 2

The coarticulation plugin list (``importlib.metadata`` entry points, which a batch
manifest consults for every row) is cached in the children: it does not change during
a run and would otherwise dominate the batch formats' time.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import random
import resource
import shutil
import sys
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]


def run_format(name: str, n: int, seed: int, memory_mb: int,
               progress: str | None = None) -> dict:
    """Read ``n`` inputs of format ``name`` in this (child) process; return the figures."""
    from fuzz_harness import formats

    import festvis.coarticulation as coart

    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (memory_mb * 1024 * 1024, hard))
    coart._plugins = functools.cache(coart._plugins)
    fmt = formats()[name]
    counts = {"ok": 0, "refused": 0}
    others: dict[str, dict] = {}
    work = Path(tempfile.mkdtemp(prefix=f"festvis-fuzz-{name}-",
                                 dir="/dev/shm" if os.access("/dev/shm", os.W_OK) else None))
    start = time.perf_counter()
    try:
        _loop(fmt, n, seed, work, counts, others, progress, name, start)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"format": name, "inputs": n, **counts,
            "other_exceptions": sum(e["count"] for e in others.values()), "others": others,
            "seconds": round(time.perf_counter() - start, 1),
            "slowest_s": round(_slowest[0], 3), "slowest_seed": _slowest[1],
            "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "memory_limit_mib": memory_mb}


_slowest = [0.0, -1]


def _loop(fmt, n: int, seed: int, work: Path, counts: dict, others: dict,
          progress: str | None, name: str, start: float) -> None:
    """Read the ``n`` inputs, counting outcomes into ``counts`` and ``others``."""
    from fuzz_harness import consume

    for i in range(n):
        case = seed * 1_000_003 + i
        data = fmt.generate(random.Random(case))
        t = time.perf_counter()
        try:
            counts[consume(fmt, data, work)] += 1
        except Exception as exc:  # anything but FestvisError is a finding
            key = f"{type(exc).__name__}"
            entry = others.setdefault(key, {"count": 0, "seed": case,
                                            "message": str(exc)[:200],
                                            "where": traceback.format_exc().splitlines()[-3:]})
            entry["count"] += 1
        dt = time.perf_counter() - t
        if dt > _slowest[0]:
            _slowest[:] = [dt, case]
        if progress and (i + 1) % 5000 == 0:  # figures so far, should the run be stopped
            Path(progress).write_text(json.dumps(
                {"format": name, "inputs": i + 1, **counts, "others": others,
                 "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                 "seconds": round(time.perf_counter() - start, 1)}) + "\n")


def main(argv: list[str] | None = None) -> int:
    from fuzz_harness import formats

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="inputs per format")
    parser.add_argument("--seed", type=int, default=18)
    parser.add_argument("--jobs", type=int, default=1, help="formats fuzzed at once")
    parser.add_argument("--memory-mb", type=int, default=3072,
                        help="address-space limit of each child (RLIMIT_AS), MiB")
    parser.add_argument("--formats", nargs="*", default=None)
    parser.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = parser.parse_args(argv)
    names = args.formats or sorted(formats())
    print(f"festvis fuzz: {args.n} inputs per format, seed {args.seed}, RLIMIT_AS "
          f"{args.memory_mb} MiB, load average {os.getloadavg()[0]:.1f}", flush=True)
    results = []
    # one fresh process per format: its peak RSS is that format's alone
    with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn"),
                             max_tasks_per_child=1) as pool:
        futures = [pool.submit(run_format, name, args.n, args.seed, args.memory_mb,
                               None if args.json is None else f"{args.json}.{name}.partial")
                   for name in names]
        for future in futures:
            r = future.result()
            results.append(r)
            print(f"{r['format']:14s} {r['inputs']:>7d} inputs  ok {r['ok']:>6d}  refused "
                  f"{r['refused']:>6d}  other exceptions {r['other_exceptions']:>3d}  "
                  f"{r['seconds']:>7.1f} s  slowest {r['slowest_s']:.3f} s  peak RSS "
                  f"{r['peak_rss_mib']:.0f} MiB", flush=True)
            for kind, e in r["others"].items():
                print(f"    {kind} x{e['count']} (seed {e['seed']}): {e['message']}")
                for line in e["where"]:
                    print(f"        {line}")
            if args.json is not None:
                args.json.write_text(json.dumps(results, indent=1) + "\n")
    bad = sum(r["other_exceptions"] for r in results)
    print(f"total: {sum(r['inputs'] for r in results)} inputs, {bad} exceptions other than "
          f"FestvisError; load average {os.getloadavg()[0]:.1f}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
