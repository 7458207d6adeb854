"""Benchmark: end-to-end render speed of two head models (segments to MP4 with audio).

For each head: read a segmentation with its recording (espeak-ng's German sentences, made
once), compute the curves (default coarticulation model), render 640x480 at 25 fps and
encode the MP4 with the audio muxed in -- what ``festvis render SEGMENTS --audio WAV -o
out.mp4`` does. The heads run interleaved (A B A B A B) so that a machine shared with other
work loads both alike; the median wall-clock time of the runs of each head is printed with
the load average before and after, and the median CPU time (which depends far less on the
other work). Nothing is asserted.

Run::

    python scripts/bench_head.py OLD.npz [NEW.npz] [--runs 3] [--size 640x480] [--fps 25]

NEW defaults to the bundled head. The head before issue 13 (the procedural one) is, e.g.,
``git show 01ccdb4:festvis/assets/generic_head.npz > /tmp/old_head.npz``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

TEXT = ("Guten Tag, wie geht es Ihnen? Mama baut eine Mauer, und der Hund bellt im Garten. "
        "Die Sonne scheint, und wir gehen heute Nachmittag spazieren.")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new", nargs="?", default=None)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--fps", type=float, default=25.0)
    args = parser.parse_args(argv)
    from festvis.curves import compute_curves
    from festvis.model import load_model
    from festvis.phonesets import canonicalize
    from festvis.render import RenderOptions, render_animation
    from festvis.tts.espeak import synthesize

    w, h = (int(v) for v in args.size.lower().split("x"))
    tmp = Path(tempfile.mkdtemp(prefix="bench-head-"))
    utt, wav = synthesize(TEXT, wav_out=tmp / "speech.wav")
    utt = canonicalize(utt)
    heads = {"old": args.old, "new": args.new}
    times: dict[str, list[float]] = {k: [] for k in heads}
    cpu: dict[str, list[float]] = {k: [] for k in heads}

    def cpu_now() -> float:
        me = resource.getrusage(resource.RUSAGE_SELF)
        kids = resource.getrusage(resource.RUSAGE_CHILDREN)
        return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    info = {}
    print(f"{utt.end:.2f} s of speech, {args.size} at {args.fps:g} fps; "
          f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for run in range(args.runs):
        for key, path in heads.items():
            t0, c0 = time.perf_counter(), cpu_now()
            model = load_model(path)
            curves = compute_curves(utt, model, fps=args.fps)
            render_animation(model, curves.alpha, args.fps, tmp / f"{key}{run}.mp4",
                             segments_end=utt.end, audio=wav,
                             options=RenderOptions(size=(w, h)), quiet=True)
            times[key].append(time.perf_counter() - t0)
            cpu[key].append(cpu_now() - c0)
            info[key] = f"{model.n_vertices} vertices, {len(model.faces)} triangles"
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    med = {k: statistics.median(v) for k, v in times.items()}
    for key in heads:
        print(f"{key}: {heads[key] or 'bundled head'} ({info[key]}): median {med[key]:.2f} s "
              f"of {args.runs} runs ({' '.join(f'{t:.2f}' for t in times[key])}); "
              f"{utt.end / med[key]:.2f}x real time; CPU time (this process, its renderer "
              f"threads and ffmpeg) median {statistics.median(cpu[key]):.2f} s")
    print(f"new / old: wall {med['new'] / med['old']:.3f}, CPU "
          f"{statistics.median(cpu['new']) / statistics.median(cpu['old']):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
