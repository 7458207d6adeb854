"""Benchmark: how long loading a model file takes, and one frame's render vertices.

Prints the median and worst of several cold loads (the file is read and validated each time;
the in-process cache of :func:`festvis.model.load_model` is bypassed), the time of the first
render-vertex computation (which builds the render basis) and of one frame after that.

Usage::

    python scripts/bench_model_load.py [MODEL] [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", nargs="?", default=None)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    import numpy as np

    from festvis.model import GENERIC_HEAD
    from festvis.model.modelfile import load_model_file
    from festvis.resources import asset_path

    t_import = time.perf_counter() - t0
    path = Path(args.model) if args.model else asset_path(GENERIC_HEAD)
    loads, cpus, firsts, frames = [], [], [], []
    for _ in range(args.repeat):
        t, c = time.perf_counter(), time.process_time()
        model = load_model_file(path)
        loads.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        a = model.alpha_of("a:") if model.has_viseme("a:") else np.zeros(6)
        t = time.perf_counter()
        model.render_vertices(a)
        firsts.append(time.perf_counter() - t)
        t = time.perf_counter()
        for _ in range(25):
            model.render_vertices(a)
        frames.append((time.perf_counter() - t) / 25)
    ms = 1000.0
    print(f"model: {path} ({path.stat().st_size / 1e6:.2f} MB, {model.n_points} points, "
          f"{model.n_vertices} render vertices)")
    print(f"import festvis.model: {t_import * ms:.1f} ms")
    print(f"load + validate: median {statistics.median(loads) * ms:.1f} ms, "
          f"max {max(loads) * ms:.1f} ms over {args.repeat} loads (wall clock); CPU time "
          f"median {statistics.median(cpus) * ms:.1f} ms")
    print(f"first render_vertices (builds the render basis): "
          f"median {statistics.median(firsts) * ms:.1f} ms")
    print(f"render_vertices per frame afterwards: median {statistics.median(frames) * ms:.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
