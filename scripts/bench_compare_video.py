"""Benchmark ``festvis compare`` with four models and the video grid (issue 16: <= 6 s).

Runs the real command (a fresh process each time, as a user would) on MBROLA's 3.9 s
German demo ``mbrolav_de1_w9.pho`` (``/work/shared/realdata`` or ``--pho``) with the
models spline, cohen-massaro, linear and pchip, speech by MBROLA de1, and the video
grid at the command's default size (640x480 a head; more sizes with ``--size``; the
report without the video with ``--no-video-too``). Every figure is the median of
``--repeat`` runs: the wall-clock time, and the CPU time of the command with all its
processes (Python, llvmpipe's threads, ffmpeg, MBROLA, the plotting process), which
depends less on what else the machine runs. The load average is printed before
every run: wall-clock figures mean something only on an otherwise idle machine.

``--baseline REV`` also runs the command from a checkout of git revision ``REV``
(``git archive`` into a temporary folder, on ``PYTHONPATH``), alternating with the
working tree run by run, so that old and new see the same machine.

Usage::

    python scripts/bench_compare_video.py [--repeat 3] [--size 640x480 ...]
        [--no-video-too] [--baseline 9f534e4] [--pho FILE]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

PHO = Path("/work/shared/realdata/pho/mbrolav_de1_w9.pho")
MODELS = "spline,cohen-massaro,linear,pchip"
ROOT = Path(__file__).resolve().parent.parent


def children_cpu() -> float:
    """CPU seconds of the finished child processes (and theirs) so far."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return kids.ru_utime + kids.ru_stime


def load() -> str:
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def run_once(tree: Path, pho: Path, extra: list[str]) -> tuple[float, float, float]:
    """(wall s, CPU s, 1-minute load average before) of one ``festvis compare`` run."""
    out = Path(tempfile.mkdtemp(prefix="festvis-bench-compare-")) / "report"
    cmd = [sys.executable, "-m", "festvis", "compare", str(pho), "--coarticulation", MODELS,
           "--mbrola", "de1", "-o", str(out), "-q", *extra]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    before = os.getloadavg()[0]
    c0, t0 = children_cpu(), time.perf_counter()
    result = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tree)
    wall, used = time.perf_counter() - t0, children_cpu() - c0
    if result.returncode != 0:
        raise SystemExit(f"festvis compare failed ({tree}): {result.stderr.strip()}")
    if "--no-video" not in extra and not (out / "compare.mp4").is_file():
        raise SystemExit(f"no video written by {tree}")
    shutil.rmtree(out.parent, ignore_errors=True)
    return wall, used, before


def checkout(rev: str, into: Path) -> Path:
    """The files of git revision ``rev`` of this repository, unpacked under ``into``."""
    archive = into / "rev.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), rev], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into / "tree", filter="data")
    return into / "tree"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", nargs="+", default=["640x480"],
                        help="head sizes of the video grid (default: the command's, 640x480)")
    parser.add_argument("--no-video-too", action="store_true",
                        help="also time the report without the video (--no-video)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline", metavar="REV", help="also time git revision REV")
    parser.add_argument("--pho", type=Path, default=PHO)
    args = parser.parse_args()
    if not args.pho.is_file():
        raise SystemExit(f"no such .pho: {args.pho}")
    print(f"festvis compare {args.pho.name}, models {MODELS}, MBROLA de1; "
          f"{os.cpu_count()} CPUs, load average {load()}")
    cases = [(f"video {s}", ["--size", s]) for s in args.size]
    if args.no_video_too:
        cases.append(("no video", ["--no-video"]))
    with tempfile.TemporaryDirectory(prefix="festvis-bench-rev-") as tmp:
        trees = [("this tree", ROOT)]
        if args.baseline:
            trees.insert(0, (f"baseline {args.baseline}", checkout(args.baseline, Path(tmp))))
        for name, extra in cases:
            runs: dict[str, list[tuple[float, float, float]]] = {t: [] for t, _ in trees}
            for _ in range(args.repeat):  # alternate the trees: the same machine for both
                for tree_name, tree in trees:
                    runs[tree_name].append(run_once(tree, args.pho, extra))
            for tree_name, _ in trees:
                r = runs[tree_name]
                wall = statistics.median(x[0] for x in r)
                used = statistics.median(x[1] for x in r)
                each = ", ".join(f"{w:.2f} s / {c:.2f} s CPU (load {ld:.1f})" for w, c, ld in r)
                print(f"{name:14s} {tree_name:18s} median {wall:6.2f} s wall, {used:6.2f} s CPU; "
                      f"runs: {each}")
            sys.stdout.flush()
    print(f"load average at the end {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
