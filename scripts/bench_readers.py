"""Benchmark the readers: time to read + canonicalize, per format, real and large inputs.

Prints, for every real file in ../shared/realdata (grouped by format) and for
large synthetic files (a 1-hour MBROLA .pho, HTK label file and long-format
TextGrid of ~50,000 segments each), the wall-clock time of ``read`` and of
``canonicalize`` and the throughput in segments per second, plus the peak
Python memory (tracemalloc) of the large cases.

Usage: python scripts/bench_readers.py [--repeat N]
"""

from __future__ import annotations

import argparse
import random
import tempfile
import time
import tracemalloc
from collections import defaultdict
from pathlib import Path

from festvis.errors import FestvisError
from festvis.phonesets import canonicalize
from festvis.readers import read

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
PHONES = ["a:", "a", "e:", "E", "i:", "I", "o:", "O", "u:", "U", "@", "6", "aI", "aU", "p", "b",
          "t", "d", "k", "g", "f", "v", "s", "z", "S", "C", "x", "h", "m", "n", "N", "l", "R", "j"]


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def synthetic(dirpath: Path, n: int) -> dict[str, Path]:
    rng = random.Random(0)
    durs = [rng.randint(30, 150) for _ in range(n)]
    labels = [rng.choice(PHONES) for _ in range(n)]
    pho = dirpath / "big.pho"
    pho.write_text("".join(f"{p} {d} 50 {100 + k % 50}\n" for k, (p, d) in
                           enumerate(zip(labels, durs, strict=True))))
    lab = dirpath / "big.lab"
    t, rows = 0, []
    for p, d in zip(labels, durs, strict=True):
        rows.append(f"{t * 10000} {(t + d) * 10000} {p}\n")
        t += d
    lab.write_text("".join(rows))
    tg = dirpath / "big.TextGrid"
    total = t / 1000
    head = (f'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = {total}\n'
            f'tiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = "IntervalTier"\n'
            f'        name = "MAU"\n        xmin = 0\n        xmax = {total}\n'
            f'        intervals: size = {n}\n')
    body, t = [], 0
    for k, (p, d) in enumerate(zip(labels, durs, strict=True), start=1):
        body.append(f"        intervals [{k}]:\n            xmin = {t / 1000}\n"
                    f"            xmax = {(t + d) / 1000}\n            text = \"{p}\"\n")
        t += d
    tg.write_text(head + "".join(body))
    return {"pho": pho, "htk": lab, "textgrid": tg}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--segments", type=int, default=50_000)
    args = parser.parse_args()

    per_format: dict[str, list[tuple[float, float, int]]] = defaultdict(list)
    for path in sorted(REALDATA.glob("*/*")):
        if path.parent.name == "phonesets" or path.name.endswith((".txt", ".md")):
            continue
        try:
            t_read, utt = best_of(lambda p=path: read(p), args.repeat)
            t_can, _ = best_of(lambda u=utt: canonicalize(u, unknown="warn"), args.repeat)
        except FestvisError:  # files that fail are listed by tests/test_readers_real.py
            continue
        per_format[utt.format].append((t_read, t_can, len(utt.segments)))
    print(f"real files (best of {args.repeat}):")
    print(f"  {'format':<14} {'files':>5} {'segments':>9} {'read ms/file':>13} "
          f"{'canon ms/file':>14}")
    for fmt, rows in sorted(per_format.items()):
        n = len(rows)
        print(f"  {fmt:<14} {n:>5} {sum(r[2] for r in rows):>9} "
              f"{1000 * sum(r[0] for r in rows) / n:>13.2f} "
              f"{1000 * sum(r[1] for r in rows) / n:>14.2f}")

    print(f"large synthetic files ({args.segments} segments each, best of {args.repeat}):")
    with tempfile.TemporaryDirectory() as tmp:
        files = synthetic(Path(tmp), args.segments)
        for fmt, path in files.items():
            size_mb = path.stat().st_size / 1e6
            t_read, utt = best_of(lambda p=path: read(p), args.repeat)
            t_can, _ = best_of(lambda u=utt: canonicalize(u), args.repeat)
            tracemalloc.start()
            canonicalize(read(path))
            peak = tracemalloc.get_traced_memory()[1] / 1e6
            tracemalloc.stop()
            print(f"  {fmt:<9} {size_mb:6.1f} MB  read {t_read:6.3f} s "
                  f"({len(utt.segments) / t_read:9.0f} seg/s)  canonicalize {t_can:6.3f} s "
                  f"({len(utt.segments) / t_can:9.0f} seg/s)  peak {peak:6.1f} MB")


if __name__ == "__main__":
    main()
