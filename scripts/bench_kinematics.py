#!/usr/bin/env python3
"""Benchmark the kinematic limiter: its CPU cost per three-second batch stimulus.

Takes the German sentences of ``scripts/bench_batch.py`` (about 3 s each, built-in
TTS), and for each coarticulation model computes the trajectory the limiter gets
(the 100 frames/s grid of :func:`festvis.coarticulation.kinematics.limit_trajectory`,
rounding lead applied), then times :func:`limit_kinematics` on it twice in the same
run: with the LPs handed to SciPy's HiGHS directly (what festvis does) and through
:func:`scipy.optimize.linprog` (what it did before), checking that both give the same
alpha to the bit. Prints, per model, the windows solved per item and the CPU
milliseconds per item of each path (best of ``--repeat``, ``time.process_time``), with
the load average.

Usage::

    python scripts/bench_kinematics.py [--items 20] [--models cohen-massaro,spline]
                                       [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch import sentences

from festvis.coarticulation import _highs, available_models, get_model
from festvis.coarticulation import kinematics as kin


def limiter_inputs(texts: list[str], model_name: str, head, vmap) -> list[tuple]:
    """(alpha, grid, targets) the limiter receives for each text."""
    from festvis.coarticulation.poststeps import shown_trajectory
    from festvis.frames import frame_times
    from festvis.phonesets import canonicalize
    from festvis.tts.espeak import synthesize
    from festvis.visemes import select_targets

    out = []
    real = kin.limit_kinematics
    with tempfile.TemporaryDirectory() as tmp:
        for i, text in enumerate(texts):
            utt, _ = synthesize(text, wav_out=Path(tmp) / f"{i}.wav")
            utt = canonicalize(utt)
            targets = select_targets(utt, vmap, 25.0, head)
            seen: list[tuple] = []

            def grab(alpha, t, model, tg=(), limits=None, seen=seen):
                seen.append((np.array(alpha), np.array(t), list(tg)))
                return real(alpha, t, model, tg, limits)

            kin.limit_kinematics = grab
            try:
                shown_trajectory(get_model(model_name), utt, targets,
                                 frame_times(utt.duration, 25.0), head, vmap, 25.0)
            finally:
                kin.limit_kinematics = real
            out.append(seen[0])
    return out


def timed(cases: list[tuple], head, repeat: int, use_binding: bool) -> tuple[float, list]:
    """Best CPU seconds for all ``cases`` and the results."""
    real = _highs.solve_lp
    _highs.solve_lp = lambda lp: real(lp, use_binding=use_binding)
    try:
        best, results = float("inf"), []
        for _ in range(repeat):
            start = time.process_time()
            results = [kin.limit_kinematics(a, t, head, tg) for a, t, tg in cases]
            best = min(best, time.process_time() - start)
    finally:
        _highs.solve_lp = real
    return best, results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=20)
    parser.add_argument("--models", default=",".join(available_models()))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from festvis.model import load_model
    from festvis.visemes import load_viseme_map

    head, vmap = load_model(), load_viseme_map("default")
    texts = sentences(args.items)
    print(f"kinematic limiter on {len(texts)} sentences of about 3 s (scripts/bench_batch.py), "
          f"100 frames/s grid; HiGHS binding: {'yes' if _highs._binding() else 'NO'}; "
          f"load average {'{:.2f} {:.2f} {:.2f}'.format(*os.getloadavg())}")
    print(f"{'model':<15} {'windows/item':>12} {'linprog ms/item':>16} {'direct ms/item':>15} "
          f"{'speed-up':>9} {'same':>5}")
    solved: list[int] = []
    real = _highs.solve_lp
    all_same = True
    for name in [m for m in args.models.split(",") if m]:
        cases = limiter_inputs(texts, name, head, vmap)
        _highs.solve_lp = lambda lp, **kw: (solved.append(1), real(lp, **kw))[1]
        try:
            for a, t, tg in cases:
                kin.limit_kinematics(a, t, head, tg)
        finally:
            _highs.solve_lp = real
        windows, solved[:] = len(solved), []
        slow, ref = timed(cases, head, args.repeat, use_binding=False)
        fast, new = timed(cases, head, args.repeat, use_binding=True)
        same = all(np.array_equal(x, y) for x, y in zip(ref, new, strict=True))
        all_same &= same
        n = len(cases)
        print(f"{name:<15} {windows / n:>12.1f} {1000 * slow / n:>16.1f} {1000 * fast / n:>15.1f} "
              f"{slow / fast:>8.1f}x {'yes' if same else 'NO':>5}")
    return 0 if all_same else 1


if __name__ == "__main__":
    sys.exit(main())
