"""Benchmark the command ``festvis compare``: four models with and without the video grid.

Runs the real command (a fresh process each time, as a user would) on MBROLA's 3.9 s
German demo ``mbrolav_de1_w9.pho`` (``/work/shared/realdata`` or ``--pho``) with the
models spline, cohen-massaro, linear and pchip, speech by MBROLA de1, once without
the video (``--no-video``) and then with the video grid at each ``--size`` (the size
of each head; the command's default is 640x480). Every figure is the median of
``--repeat`` runs, printed with each run and the load average before it, and the CPU
time of the command (all its processes: Python, llvmpipe's threads, ffmpeg, MBROLA).

Usage::

    python scripts/bench_compare_video.py [--size 640x480 320x240] [--repeat 3] [--pho FILE]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PHO = Path("/work/shared/realdata/pho/mbrolav_de1_w9.pho")
MODELS = "spline,cohen-massaro,linear,pchip"


def children_cpu() -> float:
    """CPU seconds of the finished child processes so far."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return kids.ru_utime + kids.ru_stime


def run_once(pho: Path, extra: list[str]) -> tuple[float, float, float]:
    """(wall s, CPU s, load average before) of one ``festvis compare`` run."""
    out = Path(tempfile.mkdtemp(prefix="festvis-bench-compare-")) / "report"
    cmd = [sys.executable, "-m", "festvis", "compare", str(pho), "--coarticulation", MODELS,
           "--mbrola", "de1", "-o", str(out), *extra]
    load = os.getloadavg()[0]
    c0, t0 = children_cpu(), time.perf_counter()
    result = subprocess.run(cmd, capture_output=True, text=True)
    wall, used = time.perf_counter() - t0, children_cpu() - c0
    if result.returncode != 0:
        raise SystemExit(f"festvis compare failed: {result.stderr.strip()}")
    shutil.rmtree(out.parent, ignore_errors=True)
    return wall, used, load


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", nargs="+", default=["640x480", "320x240"])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--pho", type=Path, default=PHO)
    args = parser.parse_args()
    if not args.pho.is_file():
        raise SystemExit(f"no such .pho: {args.pho}")
    print(f"festvis compare {args.pho.name}, models {MODELS}, MBROLA de1; "
          f"{os.cpu_count()} CPUs, load average {'{:.2f} {:.2f} {:.2f}'.format(*os.getloadavg())}")
    cases = [("no video", ["--no-video"])] + [(f"video {s}", ["--size", s]) for s in args.size]
    for name, extra in cases:
        runs = [run_once(args.pho, extra) for _ in range(args.repeat)]
        wall = statistics.median(r[0] for r in runs)
        used = statistics.median(r[1] for r in runs)
        each = ", ".join(f"{w:.1f} s (load {ld:.1f})" for w, _, ld in runs)
        print(f"{name:16s} median {wall:6.2f} s wall, {used:6.2f} s CPU "
              f"(2 idle cores: at least {used / 2:.1f} s); runs: {each}")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
