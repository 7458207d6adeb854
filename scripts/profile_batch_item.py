#!/usr/bin/env python3
"""Where a batch item's CPU time goes: per-item seconds by stage, as a batch worker makes it.

Makes the items of ``scripts/bench_batch.py``'s manifest one after the other in this
process, set up as a pool worker is (one BLAS thread, llvmpipe drawing on this
thread), and charges the CPU time of this process and of the children it waited for
(espeak-ng, ffmpeg) to the stage running at the time:

- ``tts``: the built-in TTS and reading the utterance (the espeak-ng server's CPU,
  counted when it ends after the last item, is spread evenly over the items);
- ``soundtrack``: the WAV, with speech-shaped noise on every fourth item;
- ``curves``: the coarticulation model and its post-steps, ``of which limiter``: the
  kinematic limiter (:func:`festvis.coarticulation.kinematics.limit_kinematics`);
- ``scene``: the render scene and the camera framing (made once per worker and look,
  then taken from the model's cache);
- ``renderer``: creating the renderer (EGL context, programs, buffers; once per worker
  and look: the next video goes on with the renderer of the one before,
  :func:`festvis.render.base.pooled_renderer`);
- ``frames+encode``: drawing the frames and encoding them (ffmpeg, with the audio);
- ``record``: hashing the outputs and writing the item's record;
- ``other``: the rest of the item.

The first ``--warm`` items (a worker's start: imports, the model, per-model caches)
are reported apart from the items after them (the steady state). Prints the per-item
figures and the load average; nothing is asserted (speed is measured, not tested).

Usage::

    python scripts/profile_batch_item.py [--items 12] [--warm 2] [--size 640x480]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch import write_manifest

STAGES = ("tts", "soundtrack", "curves", "of which limiter", "scene", "renderer",
          "frames+encode", "record", "other")


def cpu() -> float:
    """CPU seconds of this process and of its waited-for children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


class Meter:
    """Charges CPU time to the innermost running stage (nested stages are subtracted
    from the outer one, except the limiter, which is reported inside ``curves``)."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = defaultdict(float)
        self.stack: list[tuple[str, float]] = []

    def wrap(self, owner, name: str, stage: str) -> None:
        real = getattr(owner, name)

        def timed(*args, **kwargs):
            start = cpu()
            self.stack.append((stage, start))
            try:
                return real(*args, **kwargs)
            finally:
                self.stack.pop()
                used = cpu() - start
                self.spent[stage] += used
                if self.stack and stage != "of which limiter":
                    self.spent[self.stack[-1][0]] -= used

        setattr(owner, name, timed)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=12)
    parser.add_argument("--warm", type=int, default=2)
    parser.add_argument("--size", default="640x480")
    args = parser.parse_args()
    if args.items <= args.warm:
        parser.error("--items must be more than --warm")

    start_cpu = cpu()
    import festvis.render
    from festvis import api
    from festvis.batch import executors, item
    from festvis.batch.config import resolve_manifest
    from festvis.batch.manifest import read_manifest
    from festvis.coarticulation import kinematics
    from festvis.render import animate, reuse
    from festvis.tts import _espeak_server

    executors._init_worker()
    executors.pin_blas_threads()
    meter = Meter()
    meter.wrap(item, "load_source", "tts")
    meter.wrap(item, "_soundtrack", "soundtrack")
    meter.wrap(api, "compute_curves", "curves")
    meter.wrap(kinematics, "limit_kinematics", "of which limiter")
    meter.wrap(animate, "_job_scene", "scene")
    meter.wrap(reuse, "create_renderer", "renderer")
    meter.wrap(festvis.render, "render_curves", "frames+encode")
    meter.wrap(item, "write_record", "record")
    imports = cpu() - start_cpu
    with tempfile.TemporaryDirectory(prefix="festvis-profile-") as tmp:
        root = Path(tmp)
        write_manifest(root / "m.csv", args.items, args.size, 25.0)
        (root / "out").mkdir()
        configs = resolve_manifest(read_manifest(root / "m.csv"), root / "out", None)
        runs = []
        for config in configs:
            meter.spent.clear()
            c0, t0 = cpu(), time.perf_counter()
            status, rec = executors.work(config, str(root / "out"))
            if status != "made":
                print(f"{config.id} failed: {rec}")
                return 1
            total = cpu() - c0
            spent = dict(meter.spent)
            spent["other"] = total - sum(v for k, v in spent.items() if k != "of which limiter")
            runs.append((total, rec["frames"], time.perf_counter() - t0, spent))
    # the espeak-ng server's CPU (its forked syntheses) counts when it ends: spread it
    # over the items, whose syntheses it made
    c0 = cpu()
    _espeak_server.stop()
    server = (cpu() - c0) / len(runs)
    for run in runs:
        run[3]["tts"] = run[3].get("tts", 0.0) + server
    runs = [(total + server, frames, wall, spent) for total, frames, wall, spent in runs]
    load = "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    print(f"per-item CPU of {args.items} batch items ({args.size}, 25 frames/s, built-in TTS, "
          f"1 in 4 with speech-shaped noise), as a pool worker makes them; load average {load}; "
          f"imports before the first item {imports:.2f} s")
    for label, part in (("first " + str(args.warm), runs[:args.warm]),
                        ("then " + str(len(runs) - args.warm), runs[args.warm:])):
        n = len(part)
        total = sum(r[0] for r in part) / n
        frames = sum(r[1] for r in part) / n
        wall = sum(r[2] for r in part) / n
        cells = " ".join(f"{s} {sum(r[3].get(s, 0.0) for r in part) / n:.3f}" for s in STAGES)
        print(f"{label} items: CPU {total:.3f} s/item ({1000 * total / frames:.1f} ms a frame, "
              f"{frames:.0f} frames), wall {wall:.2f} s/item; {cells}")
    steady = runs[args.warm:]
    frames_s = sum(r[3]["frames+encode"] for r in steady) / sum(r[1] for r in steady)
    outside = sum(r[0] - r[3]["frames+encode"] for r in steady) / len(steady)
    print(f"steady state: frames+encode {1000 * frames_s:.1f} ms a frame; outside the frames "
          f"{outside:.3f} s/item")
    return 0


if __name__ == "__main__":
    sys.exit(main())
