#!/usr/bin/env python3
"""Benchmark the coarticulation models: phones per second for long utterances.

Builds reproducible pseudo-German utterances (German SAMPA phones with typical
durations, a pause every few words) of 60 s and 600 s, selects their targets
with the default viseme map, and times every coarticulation model's
``trajectory`` at 25 and 100 frames/s. Prints phones/s and microseconds per
phone; the cost per phone must not grow with the length (the ratio column
compares 600 s with 60 s). Each figure is the best of ``--repeat`` runs of as
many calls as take at least 0.2 s (``timeit``), timed in CPU time of this
process (``time.process_time``), so that short runs and other processes on a
busy machine disturb the figures less.

Usage::

    python scripts/bench_coarticulation.py [--repeat N] [--models spline,cohen-massaro]
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from festvis.coarticulation import available_models, get_model
from festvis.segments import Segment, Utterance
from festvis.visemes import attach_alpha, n_frames, place_targets

VOWELS = ["a", "a:", "i:", "I", "u:", "U", "o:", "O", "e:", "E", "@", "6", "y:", "Y", "aI",
          "aU", "OY"]
CONSONANTS = ["p", "b", "m", "f", "v", "t", "d", "s", "z", "n", "l", "S", "C", "j", "k", "g",
              "N", "x", "R", "h", "ts", "pf", "?"]


class RandomVisemes:
    """Stands in for an articulatory model: a fixed pseudo-random alpha per viseme."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.table: dict[str, np.ndarray] = {"_": np.zeros(6)}

    def alpha_of(self, label: str) -> np.ndarray:
        if label not in self.table:
            self.table[label] = self.rng.normal(0.0, 1.0, 6)
        return self.table[label]


def pseudo_german(seconds: float, seed: int = 0) -> Utterance:
    """CV(C) syllables of typical durations, pauses of 0.2-0.6 s every 1-3 s of speech."""
    rng = np.random.default_rng(seed)
    segs: list[Segment] = []
    t = 0.0
    next_pause = rng.uniform(1, 3)
    while t < seconds:
        if t >= next_pause:
            ph, d = "_", rng.uniform(0.2, 0.6)
            next_pause = t + d + rng.uniform(1, 3)
        elif segs and segs[-1].phone in VOWELS:
            ph, d = str(rng.choice(CONSONANTS)), rng.uniform(0.05, 0.11)
        else:
            ph = str(rng.choice(VOWELS))
            d = rng.uniform(0.09, 0.18) if ":" in ph or len(ph) == 2 else rng.uniform(0.05, 0.1)
        d = min(d, seconds - t) if seconds - t > 0.01 else d
        segs.append(Segment(ph, t, t + d, phone=ph))
        t += d
    return Utterance(segs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5,
                    help="timing runs of >= 0.2 s each (the best is reported)")
    ap.add_argument("--models", default=",".join(available_models()),
                    help="comma-separated model names (default: all)")
    ap.add_argument("--lengths", default="60,600", help="utterance lengths in seconds")
    ap.add_argument("--fps", default="25,100", help="frame rates")
    args = ap.parse_args()
    models = [m for m in args.models.split(",") if m]
    lengths = [float(x) for x in args.lengths.split(",")]
    rates = [float(x) for x in args.fps.split(",")]
    vis = RandomVisemes()

    print(f"{'model':<14} {'speech':>7} {'fps':>4} {'phones':>7} {'frames':>7} "
          f"{'cpu s':>8} {'phones/s':>10} {'us/phone':>9} {'ratio':>6}")
    per_phone: dict[tuple[str, float, float], float] = {}
    warm = pseudo_german(2.0, seed=1)  # import scipy etc. before timing
    warm_targets = attach_alpha(place_targets(warm, "default", 25.0), vis)
    for name in models:
        get_model(name).trajectory(warm.segments, warm_targets, np.arange(50) / 25.0)
    for fps in rates:
        for length in lengths:
            utt = pseudo_german(length)
            targets = attach_alpha(place_targets(utt, "default", fps), vis)
            timer = timeit.Timer(lambda u=utt, f=fps: place_targets(u, "default", f),
                                 timer=time.process_time)
            loops, _ = timer.autorange()
            select_s = min(timer.repeat(repeat=args.repeat, number=loops)) / loops
            times = np.arange(n_frames(utt.duration, fps)) / fps
            n = len(utt.segments)
            print(f"{'(selection)':<14} {length:>6.0f}s {fps:>4.0f} {n:>7} {len(times):>7} "
                  f"{select_s:>8.3f} {n / select_s:>10.0f} {1e6 * select_s / n:>9.1f}")
            for name in models:
                model = get_model(name)
                out = model.trajectory(utt.segments, targets, times)
                assert out.shape == (len(times), 6) and np.all(np.isfinite(out))
                timer = timeit.Timer(
                    lambda m=model, u=utt, k=targets, t=times: m.trajectory(u.segments, k, t),
                    timer=time.process_time)
                loops, _ = timer.autorange()  # enough calls for >= 0.2 s per measurement
                best = min(timer.repeat(repeat=args.repeat, number=loops)) / loops
                us = 1e6 * best / n
                per_phone[(name, fps, length)] = us
                base = per_phone.get((name, fps, lengths[0]))
                ratio = f"{us / base:>6.2f}" if base and length != lengths[0] else ""
                print(f"{name:<14} {length:>6.0f}s {fps:>4.0f} {n:>7} {len(times):>7} "
                      f"{best:>8.3f} {n / best:>10.0f} {us:>9.1f} {ratio}")


if __name__ == "__main__":
    main()
