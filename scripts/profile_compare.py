"""Where the time of ``festvis compare`` goes: each part timed on its own, printed.

``scripts/bench_compare_video.py`` times the whole command; this script takes it apart
(issue 16) on the same case (MBROLA's 3.9 s ``mbrolav_de1_w9.pho``, the models spline,
cohen-massaro, linear and pchip, MBROLA de1, heads at ``--size``, default 640x480),
running each part in this one process, one after the other, and printing its CPU and
wall-clock seconds:

- process start-up: a fresh ``python -m festvis compare --help`` (the command's own
  start; its video process starts about as fast);
- imports the parts pull in on first use (the readers, SciPy's interpolators for the
  spline and pchip models, matplotlib, moderngl and the renderer);
- reading the input and MBROLA's synthesis;
- the curves of the four models at the video's 25 frames/s and at the measures' 100,
  with the kinematic limiter's share of them;
- measures and analysis (:func:`festvis.compare.comparison.compare` without the curves);
- the plots (matplotlib: two figures, PNG and SVG each);
- the report's other files (CSV, Markdown, JSON, the page);
- the video grid: the renderer's set-up (GL context, shaders, texture, normals), the
  frames (vertices, the one-pass grid render, FXAA, yuv420p on the GPU, labels; ``--rgb``:
  RGB frames, as before), and the encoding (ffmpeg's CPU, from the frames kept in
  memory).

The command runs these on two cores at once (:class:`festvis.compare.video.VideoProcess`):
its wall-clock time is about the longer of the video's chain (start-up, curves at
25 frames/s, frames) and the sum of everything divided by two; the last lines print
both bounds from the figures above.

Usage::

    python scripts/bench_compare_video.py   # the whole command
    python scripts/profile_compare.py [--size 640x480] [--pho FILE]
"""

from __future__ import annotations

import argparse
import importlib
import os
import resource
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

PHO = Path("/work/shared/realdata/pho/mbrolav_de1_w9.pho")
MODELS = "spline,cohen-massaro,linear,pchip"
ROWS: list[tuple[str, float, float]] = []


def _children_cpu() -> float:
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return kids.ru_utime + kids.ru_stime


@contextmanager
def part(name: str):
    """Time the block: CPU of this process (all its threads) and its finished children."""
    c0, k0, t0 = time.process_time(), _children_cpu(), time.perf_counter()
    yield
    ROWS.append((name, time.process_time() - c0 + _children_cpu() - k0,
                 time.perf_counter() - t0))


def startup() -> tuple[float, float]:
    """(CPU s, wall s) of a fresh ``python -m festvis compare --help`` (the interpreter,
    the command line's imports and parser; median of 3)."""
    runs = []
    for _ in range(3):
        k0, t0 = _children_cpu(), time.perf_counter()
        subprocess.run([sys.executable, "-m", "festvis", "compare", "--help"], check=True,
                       stdout=subprocess.DEVNULL)
        runs.append((_children_cpu() - k0, time.perf_counter() - t0))
    runs.sort()
    return runs[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x480", help="head size in the grid (WxH)")
    parser.add_argument("--pho", type=Path, default=PHO)
    parser.add_argument("--rgb", action="store_true",
                        help="RGB frames converted by ffmpeg (the grid before yuv420p)")
    args = parser.parse_args()
    if not args.pho.is_file():
        raise SystemExit(f"no such .pho: {args.pho}")
    cell = tuple(int(v) for v in args.size.split("x"))
    print(f"festvis compare {args.pho.name}, models {MODELS}, MBROLA de1, heads {args.size}; "
          f"{os.cpu_count()} CPUs, load average {'{:.2f} {:.2f} {:.2f}'.format(*os.getloadavg())}")
    cpu, wall = startup()
    ROWS.append(("start-up: python -m festvis compare --help", cpu, wall))

    with part("imports: the command, readers, model, compare"):
        from festvis.api import read
        from festvis.coarticulation import kinematics, poststeps
        from festvis.compare import report as report_mod
        from festvis.compare.comparison import compare, model_curves
        from festvis.compare.grid import layout
        from festvis.compare.models import parse_models
        from festvis.compare.video import GridDrawer, head_scene, write_side_by_side
        from festvis.model import load_model
        from festvis.tts import mbrola
    with part("imports: SciPy's interpolators (spline, pchip models)"):
        importlib.import_module("scipy.interpolate")
    with part("imports: matplotlib (figure, Agg, SVG)"):
        for name in report_mod.PLOT_MODULES[:3]:
            importlib.import_module(name)
    with part("imports: moderngl, the renderer, imageio"):
        for name in ("moderngl", "festvis.render.moderngl_backend", "festvis.render.animate",
                     "festvis.render.video", "imageio.v2"):
            importlib.import_module(name)

    limiter = [0.0]
    original = poststeps.limit_trajectory

    def timed_limiter(*a, **k):
        c0 = time.process_time()
        try:
            return original(*a, **k)
        finally:
            limiter[0] += time.process_time() - c0

    poststeps.limit_trajectory = timed_limiter
    assert kinematics.limit_trajectory is original
    specs = parse_models(MODELS)
    with tempfile.TemporaryDirectory(prefix="festvis-profile-compare-") as tmp:
        tmp = Path(tmp)
        with part("reading: head model, .pho, MBROLA de1 synthesis"):
            head = load_model()
            utt = read(str(args.pho))
            wav = mbrola.synthesize(args.pho, "de1", tmp / "speech.wav")
        limiter[0] = 0.0
        with part("curves: 4 models at 25 frames/s (the video's)"):
            video_curves = model_curves(utt, head, specs, fps=25.0)
        lim_video = limiter[0]
        limiter[0] = 0.0
        with part("curves, measures, analysis: 4 models at 100 frames/s"):
            comp = compare(utt, head, specs, fps=25.0, analysis_fps=100.0,
                           video_curves=video_curves)
        lim_analysis = limiter[0]
        poststeps.limit_trajectory = original
        ROWS.append((f"  of which the kinematic limiter (25 and 100 frames/s: "
                     f"{lim_video:.2f} + {lim_analysis:.2f})", lim_video + lim_analysis,
                     float("nan")))
        specs_p, _ = report_mod._plot_specs(comp, tmp / "plots", wav)
        (tmp / "plots").mkdir()
        with part("plots: 2 figures, PNG and SVG (matplotlib)"):
            report_mod.draw_plots(specs_p)
        original_draw = report_mod.draw_plots
        report_mod.draw_plots = lambda specs: None  # drawn above
        try:
            with part("report: CSV, Markdown, JSON, page (without the plots)"):
                report_mod.write_report(comp, tmp / "report", video=False, audio=wav)
        finally:
            report_mod.draw_plots = original_draw
        grid = layout(len(specs), cell)
        with part("grid: renderer set-up (context, shaders, texture, normals)"):
            scene = head_scene(head, cell)
            drawer = GridDrawer(head, scene, len(specs), cols=grid.cols, yuv=not args.rgb)
        alphas = [c.channels(head) for c in video_curves]
        frames: list = []

        class Keep:  # a FrameWriter stand-in: the frames, kept for the encoder below
            def __init__(self, *a, **k):
                self.notes: list[str] = []

            def append(self, frame, copy=True):
                frames.append(frame)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                return None

        import festvis.render.video as video_mod

        writer = video_mod.FrameWriter
        video_mod.FrameWriter = Keep
        try:
            with part("grid: frames (vertices, one-pass render, FXAA, labels)"):
                write_side_by_side(tmp / "unused.mp4", head, comp.labels, alphas,
                                   utt.segments, fps=25.0, cell=cell, audio=wav,
                                   drawer=drawer, quiet=True)
        finally:
            video_mod.FrameWriter = writer
            drawer.close()
        n = len(frames)
        with part(f"encoding: {n} frames of {grid.size[0]}x{grid.size[1]} "
                  f"({drawer.pixel_format}), H.264 + AAC"), \
                writer(tmp / "v.mp4", fps=25.0, size=grid.size, audio=wav, n_frames=n,
                       pixel_format=drawer.pixel_format) as w:
            for f in frames:
                w.append(f, copy=False)
    width = max(len(r[0]) for r in ROWS)
    print(f"{'part':{width}s}  CPU s   wall s")
    for name, cpu, wall in ROWS:
        print(f"{name:{width}s}  {cpu:5.2f}   {wall:6.2f}")
    total = sum(c for name, c, _ in ROWS if not name.startswith("  "))
    start = ROWS[0][1]
    chain = sum(c for name, c, _ in ROWS if name.startswith((
        "start-up", "imports: the command", "imports: SciPy", "reading", "curves: 4 models",
        "grid: frames")))
    print(f"all parts {total:.2f} s CPU, with the video process's start-up {total + start:.2f}:"
          f" on two cores at least {(total + start) / 2:.2f} s; the video's chain (start-up, "
          f"imports, reading, curves at 25 frames/s, frames) {chain:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
