"""Benchmark: frames/s of rendering, of encoding, and end to end, for both backends.

A 10 s German utterance (espeak-ng, the built-in front end; the curves of the bundled
generic head with the default coarticulation model) is rendered at 640x480, 25 fps:

* render   -- alpha -> vertices (one matrix product) -> RGB frame, nothing written;
* encode   -- the rendered frames -> H.264/AAC MP4 with the utterance's audio;
* end2end  -- ``render_animation``: render and encode together (ffmpeg runs in its own
  process, so the two overlap on a multi-core machine), audio muxed in.

Run::

    python scripts/bench_render.py [--size 640x480] [--seconds 10] [--antialias fxaa|msaa|none]
                                   [--backends moderngl pyrender]

Figures are printed: wall-clock frames/s (what this run achieved, on a machine that may
be shared: the load average is printed) and CPU time per frame (this process and its
llvmpipe threads, plus ffmpeg), which depends far less on other processes; nothing is
asserted.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TEXT = ("Zwölf Boxkämpfer jagen Viktor quer über den großen Sylter Deich. "
        "Guten Tag, wie geht es Ihnen? Mama baut eine Mauer, und der Hund bellt im Garten. "
        "Die Sonne scheint, und wir gehen heute Nachmittag spazieren.")


def make_curves(seconds: float, fps: float):
    """Curves of an espeak-ng utterance, cut or extended (rest) to exactly ``seconds``."""
    from festvis.curves import compute_curves
    from festvis.model import load_model
    from festvis.phonesets import canonicalize
    from festvis.tts.espeak import synthesize

    model = load_model()
    tmp = Path(tempfile.mkdtemp(prefix="bench-render-"))
    utt, wav = synthesize(TEXT, wav_out=tmp / "speech.wav")
    curves = compute_curves(canonicalize(utt), model, fps=fps)
    n = round(seconds * fps)
    alpha = curves.alpha[:n]
    if len(alpha) < n:
        alpha = np.vstack([alpha, np.repeat(alpha[-1:], n - len(alpha), axis=0)])
    return model, alpha, wav, utt.end


def bench(backend: str, model, alpha, wav, size, fps, shading: str, antialias: str,
          samples: int) -> dict:
    from festvis.render import RenderOptions, iter_frames, render_animation
    from festvis.render.video import EncoderSettings, FrameWriter, fit_audio, read_audio

    options = RenderOptions(size=size, backend=backend, shading=shading, antialias=antialias,
                            samples=samples)
    n = len(alpha)
    # warm-up: context creation, shader compilation (not part of the per-frame cost)
    next(iter_frames(model, alpha[:1], options))

    t0, c0 = time.perf_counter(), cpu()
    frames = list(iter_frames(model, alpha, options))
    t_render, c_render = time.perf_counter() - t0, cpu() - c0

    audio = fit_audio(read_audio(wav), n / fps)  # exactly as long as the video
    out = Path(tempfile.mkdtemp(prefix="bench-render-")) / "out.mp4"
    t0, c0 = time.perf_counter(), cpu()
    with FrameWriter(out, fps=fps, size=size, audio=audio, n_frames=n,
                     encoder=EncoderSettings()) as writer:
        for f in frames:
            writer.append(f)
    t_encode, c_encode = time.perf_counter() - t0, cpu() - c0
    del frames

    t0, c0 = time.perf_counter(), cpu()
    render_animation(model, alpha, fps, out, segments_end=n / fps, audio=audio,
                     options=options, quiet=True)
    t_total, c_total = time.perf_counter() - t0, cpu() - c0
    return {"render": n / t_render, "encode": n / t_encode, "end2end": n / t_total,
            "cpu_render": 1000 * c_render / n, "cpu_encode": 1000 * c_encode / n,
            "cpu_total": 1000 * c_total / n, "bytes": out.stat().st_size}


def cpu() -> float:
    """CPU seconds used so far by this process (all threads: llvmpipe's too) and by its
    finished child processes (ffmpeg)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--backends", nargs="+", default=["moderngl", "pyrender"])
    parser.add_argument("--shading", default="vertex", choices=("vertex", "pixel"))
    parser.add_argument("--antialias", default="fxaa", choices=("fxaa", "msaa", "none"))
    parser.add_argument("--samples", type=int, default=4, help="with --antialias msaa")
    args = parser.parse_args()
    w, h = (int(x) for x in args.size.lower().split("x"))
    model, alpha, wav, speech = make_curves(args.seconds, args.fps)
    n = len(alpha)
    print(f"utterance: {args.seconds:g} s ({n} frames at {args.fps:g} fps; speech "
          f"{speech:.2f} s), {w}x{h}, shading {args.shading}, antialias {args.antialias}"
          f"{f' x{args.samples}' if args.antialias == 'msaa' else ''} (pyrender: always msaa x4), "
          f"mesh {model.render_mean.shape[0]} vertices / {len(model.faces)} triangles, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    for backend in args.backends:
        r = bench(backend, model, alpha, wav, (w, h), args.fps, args.shading, args.antialias,
                  args.samples)
        print(f"{backend:9s} render {r['render']:7.1f} frames/s   encode {r['encode']:7.1f} "
              f"frames/s   end2end {r['end2end']:7.1f} frames/s   "
              f"({r['end2end'] / args.fps:.1f}x real time; mp4 {r['bytes'] / 1e6:.2f} MB)")
        print(f"{'':9s} CPU time per frame: render {r['cpu_render']:.1f} ms, encode "
              f"{r['cpu_encode']:.1f} ms, end2end {r['cpu_total']:.1f} ms "
              f"(on 2 idle cores end2end could reach about "
              f"{2000 / r['cpu_total']:.0f} frames/s)")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
