"""Benchmark ``festvis batch``: stimuli per minute with 1 and with 2 local jobs.

Makes a manifest of N German sentences of about 3 s each (built-in TTS, condition av,
every fourth item with speech-shaped noise at 0 dB, as a perception batch would have),
runs the batch from scratch once per job count into a fresh directory, and prints the
wall-clock time, stimuli per minute and seconds of stimulus per second. Also checks
that the runs wrote byte-identical files.

Usage::

    python scripts/bench_batch.py [--items 100] [--jobs 1 2] [--size 640x480] [--fps 25]
                                  [--antialias fxaa|msaa|none]
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

SUBJECTS = ["Der Lehrer", "Die Mutter", "Ein Junge", "Das Mädchen", "Mein Nachbar",
            "Die Ärztin", "Der Bäcker", "Unsere Oma", "Ein Maler", "Die Katze"]
VERBS = ["kauft", "malt", "sucht", "findet", "bringt", "holt", "sieht", "trägt", "baut",
         "liebt"]
OBJECTS = ["einen roten Ball am Montag", "das alte Buch im Garten",
           "eine kleine Blume für Mama", "den warmen Kuchen zum Tee",
           "ein schönes Bild vom Meer", "die bunte Mütze im Winter",
           "den langen Brief aus Bonn", "ein neues Haus am See",
           "die große Uhr im Flur", "viele Äpfel vom Markt"]


def sentences(n: int) -> list[str]:
    """``n`` different German sentences of about 3 s of speech each."""
    out = []
    for i in range(n):
        out.append(f"{SUBJECTS[i % 10]} {VERBS[(i // 10) % 10]} heute früh "
                   f"{OBJECTS[(i * 3 + i // 10) % 10]}.")
    return out


def write_manifest(path: Path, n: int, size: str, fps: float) -> None:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "input", "condition", "noise", "snr_db", "size", "fps"])
        for i, text in enumerate(sentences(n)):
            noisy = i % 4 == 3
            writer.writerow([f"s{i:03d}", text, "av", "speech-shaped" if noisy else "",
                             "0" if noisy else "", size, fps])


def tree_digests(outdir: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``outdir``."""
    return {p.relative_to(outdir).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(outdir.rglob("*")) if p.is_file()}


def config_hashes(outdir: Path) -> dict[str, str]:
    results = json.loads((outdir / "results.json").read_text(encoding="utf-8"))
    return {item["id"]: item["config_hash"] for item in results["items"]}


def load_text() -> str:
    """The 1, 5 and 15 minute load averages."""
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def cpu() -> float:
    """CPU seconds of this process and its finished children (workers, ffmpeg, espeak)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=100)
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--antialias", default=None,
                        help="fxaa, msaa or none (default: the renderer's)")
    args = parser.parse_args()

    from festvis import __version__
    from festvis.batch import Defaults, run_batch

    print(f"festvis {__version__}: batch of {args.items} items, {args.size} at {args.fps:g} "
          f"frames/s, antialias {args.antialias or 'default'}, built-in TTS, 1 in 4 with "
          f"speech-shaped noise; {os.cpu_count()} CPUs, load average {load_text()}")
    digests = {}
    with tempfile.TemporaryDirectory(prefix="festvis-bench-batch-") as tmp:
        root = Path(tmp)
        manifest = root / "bench.csv"
        write_manifest(manifest, args.items, args.size, args.fps)
        for jobs in args.jobs:
            outdir = root / f"out-{jobs}"
            load = load_text()
            start, c0 = time.perf_counter(), cpu()
            report = run_batch(manifest, outdir, jobs=jobs, quiet=True,
                               defaults=Defaults(antialias=args.antialias))
            elapsed, used = time.perf_counter() - start, cpu() - c0
            if report.failed:
                print(f"  {len(report.failed)} items failed, e.g. {report.failed[0].reason}")
                return 1
            results = json.loads((outdir / "results.json").read_text(encoding="utf-8"))
            seconds = sum(item["video_duration_s"] for item in results["items"])
            frames = sum(item["frames"] for item in results["items"])
            digests[jobs] = (tree_digests(outdir), config_hashes(outdir))
            print(f"jobs={jobs}: {args.items} stimuli ({seconds:.1f} s of video, mean "
                  f"{seconds / args.items:.2f} s, {frames} frames) in {elapsed:.1f} s: "
                  f"{args.items / elapsed * 60:.1f} stimuli/min, "
                  f"{seconds / elapsed:.2f} s of stimulus per s, {frames / elapsed:.1f} frames/s; "
                  f"CPU {used:.1f} s = {1000 * used / frames:.1f} ms a frame (2 idle cores: at "
                  f"most {2 * 60 * args.items / used:.0f} stimuli/min); load average before: "
                  f"{load}")
    runs = list(digests.values())
    first_files, first_hashes = runs[0]
    differing = sorted({name for files, _ in runs[1:] for name in set(files) | set(first_files)
                        if files.get(name) != first_files.get(name)})
    changed = sorted({i for _, hashes in runs[1:] for i in hashes
                      if hashes[i] != first_hashes.get(i)})
    if not differing:
        print("outputs identical across job counts: yes")
        return 0
    print(f"outputs identical across job counts: NO ({len(differing)} of {len(first_files)} "
          f"files differ, e.g. {differing[0]})")
    if changed:
        print(f"  the configuration of {len(changed)} items changed between the runs (festvis "
              "code or data edited meanwhile), so the runs are not comparable")
    return 1


if __name__ == "__main__":
    sys.exit(main())
