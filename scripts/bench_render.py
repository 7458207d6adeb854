"""Benchmark: frames/s of rendering, of encoding, and end to end; old and new pipeline.

A German utterance (espeak-ng, the built-in front end, its text said as often as it
takes; the curves of the bundled generic head with the default coarticulation model),
cut to 60 s of speech, is rendered at 640x480, 25 fps:

* render   -- alpha -> vertices -> frame (yuv420p, as a video is rendered), nothing
  written, in this process (llvmpipe with its raster threads, as Mesa chooses them);
* encode   -- rendered frames (the first 10 s, forwards and backwards again, so that a
  long run does not hold every frame in memory) -> H.264/AAC MP4 with the audio;
* end2end  -- ``render_animation`` as ``festvis render`` runs it: each run in a fresh
  process (so that llvmpipe's threads and the render helpers are set up as for a
  user), render and encode together, audio muxed in, ``--repeat`` times per pipeline
  (median and every run printed, with the load average before each):

  - ``old``: one process, llvmpipe's raster threads, the renderer's thread writing each
    RGB frame into ffmpeg's pipe itself, ffmpeg converting to yuv420p, x264's
    ``veryfast`` as it is on x264's own threads, ffmpeg's default AAC coder, every
    triangle drawn in every frame (the pipeline before issue 16, with today's shaders);
  - ``overlap``: one process, a writer thread feeding ffmpeg while the next frames render
    (yuv420p frames from the GPU, festvis's x264 settings, as below);
  - ``new``: the default: this process and a render helper per further idle core, each
    on one raster thread (``LP_NUM_THREADS=0``), and the writer thread
    (:mod:`festvis.render.parallel`); on a busy machine no helper (then as ``overlap``);
  - ``helpers``: as ``new`` with a helper per further core whatever the load.

  The number of helpers each run used is printed.

  CPU time is the run's process and all its children (helpers, ffmpeg), from the call
  to ``render_animation`` to its return.
* short    -- a 1 s video end to end in this process, old against new (median of 5,
  alternating): a short video must not start later.
* memory   -- peak resident memory of a fresh process rendering ``--memory-seconds``
  (60 and 600 s by default) end to end in the new pipeline, at ``--memory-size``
  (small, so that 600 s takes about a minute; the pipeline's buffers do not depend on
  the frame count): the main process and, separately, its largest child (a render
  helper or ffmpeg).

Run::

    python scripts/bench_render.py [--size 640x480] [--seconds 60] [--repeat 3]
                                   [--antialias fxaa|msaa|none] [--backends moderngl]
                                   [--pipelines old overlap new]
                                   [--memory-seconds 60 600] [--memory-size 160x120]

Figures are printed: wall-clock frames/s (what this run achieved, on a machine that may
be shared: the load average is printed) and CPU time per frame, which depends far less
on other processes; nothing is asserted.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

TEXT = ("Zwölf Boxkämpfer jagen Viktor quer über den großen Sylter Deich. "
        "Guten Tag, wie geht es Ihnen? Mama baut eine Mauer, und der Hund bellt im Garten. "
        "Die Sonne scheint, und wir gehen heute Nachmittag spazieren.")


#: Frames kept from the render-alone run for the encode-alone run (10 s at 25 fps).
KEEP = 250


def make_curves(seconds: float, fps: float):
    """Curves of an espeak-ng utterance (:data:`TEXT`, said as often as it takes to last
    ``seconds``: speech throughout, about 12.5 s each), cut to exactly ``seconds``."""
    from festvis.curves import compute_curves
    from festvis.model import load_model
    from festvis.phonesets import canonicalize
    from festvis.tts.espeak import synthesize

    model = load_model()
    tmp = Path(tempfile.mkdtemp(prefix="bench-render-"))
    times = max(1, int(np.ceil(seconds / 12.0)))
    utt, wav = synthesize(" ".join([TEXT] * times), wav_out=tmp / "speech.wav")
    curves = compute_curves(canonicalize(utt), model, fps=fps)
    n = round(seconds * fps)
    alpha = curves.alpha[:n]
    if len(alpha) < n:
        alpha = np.vstack([alpha, np.repeat(alpha[-1:], n - len(alpha), axis=0)])
    return model, alpha, wav, utt.end


#: end-to-end pipelines: render_animation's arguments (``encoder``: the fields of its
#: EncoderSettings that differ from the default, see :func:`pipeline_arguments`)
PIPELINES = {"old": {"overlap": False, "processes": 1, "pixel_format": "rgb24",
                     "encoder": {"subme": None, "threads": None, "aac_coder": "twoloop"},
                     "fixed_picture": False},
             "overlap": {"overlap": True, "processes": 1},
             "new": {},
             "helpers": {"processes": os.cpu_count() or 1}}


@contextlib.contextmanager
def pipeline(name: str) -> Iterator[dict]:
    """render_animation's keyword arguments for pipeline ``name`` (its encoder included).

    Within the block, the old pipeline draws every triangle in every frame, as before
    the picture of the fixed triangles (``ModernGLRenderer.FIXED_LAYER``)."""
    from festvis.render.moderngl_backend import ModernGLRenderer
    from festvis.render.video import EncoderSettings

    kwargs = dict(PIPELINES[name])
    kwargs["encoder"] = EncoderSettings(**kwargs.pop("encoder", {}))
    saved = ModernGLRenderer.FIXED_LAYER
    ModernGLRenderer.FIXED_LAYER = kwargs.pop("fixed_picture", True)
    try:
        yield kwargs
    finally:
        ModernGLRenderer.FIXED_LAYER = saved


def bench(backend: str, model, alpha, wav, size, fps, shading: str, antialias: str,
          samples: int, repeat: int, pipelines: list[str]) -> dict:
    from festvis.render import RenderOptions, iter_frames
    from festvis.render.animate import encoder_pixel_format
    from festvis.render.video import EncoderSettings, FrameWriter, fit_audio, read_audio

    options = RenderOptions(size=size, backend=backend, shading=shading, antialias=antialias,
                            samples=samples)
    n = len(alpha)
    # warm-up: context creation, shader compilation (not part of the per-frame cost)
    yuv = encoder_pixel_format(options, "video")  # as the video pipeline renders them
    next(iter_frames(model, alpha[:1], options, pixel_format=yuv))

    # the first KEEP frames are kept for the encoder (all of 60 s would be 1.4 GB)
    t0, c0 = time.perf_counter(), cpu()
    frames = [f for k, f in enumerate(iter_frames(model, alpha, options, pixel_format=yuv))
              if k < KEEP]
    t_render, c_render = time.perf_counter() - t0, cpu() - c0

    audio = fit_audio(read_audio(wav), n / fps)  # exactly as long as the video
    tmp = Path(tempfile.mkdtemp(prefix="bench-render-"))
    out = tmp / "out.mp4"
    t0, c0 = time.perf_counter(), cpu()
    with FrameWriter(out, fps=fps, size=size, audio=audio, n_frames=n,
                     encoder=EncoderSettings(), overlap=False, pixel_format=yuv) as writer:
        for k in range(n):  # the kept frames forwards and backwards, as often as needed
            cycle, j = divmod(k, len(frames))
            writer.append(frames[j if cycle % 2 == 0 else len(frames) - 1 - j], copy=False)
    t_encode, c_encode = time.perf_counter() - t0, cpu() - c0
    encoded = out.stat().st_size
    del frames

    np.save(tmp / "alpha.npy", alpha)
    look = [backend, shading, antialias, str(samples), f"{size[0]}x{size[1]}", str(fps)]
    runs: dict[str, list] = {name: [] for name in pipelines}
    sizes = {}
    for _ in range(repeat):
        for name in pipelines:  # interleaved, so that other work loads each alike
            load = os.getloadavg()[0]
            done = subprocess.run([sys.executable, __file__, "--run-child", name,
                                   str(tmp / "alpha.npy"), str(wav), str(tmp / f"{name}.mp4"),
                                   *look], capture_output=True, text=True, check=True)
            helpers, wall, used, nbytes = done.stdout.split()[-4:]
            runs[name].append((n / float(wall), 1000 * float(used) / n, load, int(helpers)))
            sizes[name] = int(nbytes)
    return {"render": n / t_render, "encode": n / t_encode,
            "cpu_render": 1000 * c_render / n, "cpu_encode": 1000 * c_encode / n,
            "runs": runs, "bytes": encoded, "sizes": sizes}


def run_child(name: str, alpha_path: str, wav: str, out: str, backend: str, shading: str,
              antialias: str, samples: str, size: str, fps: str) -> None:
    """Child process: one end-to-end run of pipeline ``name``; print wall s, CPU s, bytes."""
    from festvis.model import load_model
    from festvis.render import RenderOptions, render_animation
    from festvis.render.video import fit_audio, read_audio

    model = load_model()
    alpha = np.load(alpha_path)
    fps_value = float(fps)
    w, h = (int(x) for x in size.split("x"))
    audio = fit_audio(read_audio(wav), len(alpha) / fps_value)
    options = RenderOptions(size=(w, h), backend=backend, shading=shading,
                            antialias=antialias, samples=int(samples))
    from festvis.render import animate

    used = []
    count = animate.helper_count
    animate.helper_count = lambda *a: used.append(count(*a)) or used[-1]  # type: ignore
    t0, c0 = time.perf_counter(), cpu()
    with pipeline(name) as kwargs:
        render_animation(model, alpha, fps_value, out, segments_end=len(alpha) / fps_value,
                         audio=audio, options=options, quiet=True, **kwargs)
    print(f"{max(used, default=0)} {time.perf_counter() - t0:.6f} {cpu() - c0:.6f} "
          f"{Path(out).stat().st_size}")


def short_video(model, alpha, wav, size, fps, backend: str) -> dict[str, float]:
    """Median wall seconds of a whole short video (render_animation) per pipeline, in this
    process (old: serial writing, one process; new: the defaults)."""
    from festvis.render import RenderOptions, render_animation
    from festvis.render.video import fit_audio, read_audio

    audio = fit_audio(read_audio(wav), len(alpha) / fps)
    out = Path(tempfile.mkdtemp(prefix="bench-render-")) / "short.mp4"
    options = RenderOptions(size=size, backend=backend)
    times: dict[str, list[float]] = {"old": [], "new": []}
    for _ in range(5):
        for name in times:
            with pipeline(name) as kwargs:
                t0 = time.perf_counter()
                render_animation(model, alpha, fps, out, segments_end=len(alpha) / fps,
                                 audio=audio, options=options, quiet=True, **kwargs)
                times[name].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def cpu() -> float:
    """CPU seconds used so far by this process (all threads: llvmpipe's too) and by its
    finished child processes (ffmpeg)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def memory_run(seconds: float, size: str, fps: float) -> None:
    """Child process: render ``seconds`` end to end; print peak RSS in MB and the time."""
    from festvis.render import RenderOptions, render_animation
    from festvis.render.video import Audio

    w, h = (int(x) for x in size.lower().split("x"))
    model, alpha, wav, _ = make_curves(seconds, fps)
    from festvis.render.video import fit_audio, read_audio

    audio: Audio = fit_audio(read_audio(wav), len(alpha) / fps)
    out = Path(tempfile.mkdtemp(prefix="bench-render-")) / "long.mp4"
    t0 = time.perf_counter()
    render_animation(model, alpha, fps, out, segments_end=len(alpha) / fps, audio=audio,
                     options=RenderOptions(size=(w, h)), quiet=True)
    elapsed = time.perf_counter() - t0
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"{peak_rss_mb():.1f} {child:.1f} {elapsed:.1f} {out.stat().st_size}")


def peak_rss_mb() -> float:
    """This process's peak resident memory in MB: VmHWM, not ``ru_maxrss``.

    Linux carries ``ru_maxrss`` over ``fork`` + ``exec`` (a child of a parent holding
    1.4 GB of frames reported 1.5 GB), while VmHWM belongs to the process's own memory.
    """
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # not Linux


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--repeat", type=int, default=3, help="end-to-end runs per pipeline")
    parser.add_argument("--backends", nargs="*", default=["moderngl"],
                        help="none: only the memory figures")
    parser.add_argument("--shading", default="vertex", choices=("vertex", "pixel"))
    parser.add_argument("--antialias", default="fxaa", choices=("fxaa", "msaa", "none"))
    parser.add_argument("--samples", type=int, default=4, help="with --antialias msaa")
    parser.add_argument("--memory-seconds", type=float, nargs="*", default=[60.0, 600.0])
    parser.add_argument("--memory-size", default="160x120")
    parser.add_argument("--pipelines", nargs="+", default=list(PIPELINES),
                        choices=list(PIPELINES))
    parser.add_argument("--memory-child", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--run-child", nargs=10, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.run_child is not None:
        run_child(*args.run_child)
        return 0
    if args.memory_child is not None:
        memory_run(args.memory_child, args.memory_size, args.fps)
        return 0
    w, h = (int(x) for x in args.size.lower().split("x"))
    model, alpha, wav, speech = make_curves(args.seconds, args.fps)
    n = len(alpha)
    print(f"utterance: {args.seconds:g} s ({n} frames at {args.fps:g} fps; speech "
          f"{speech:.2f} s, cut), {w}x{h}, shading {args.shading}, "
          f"antialias {args.antialias}"
          f"{f' x{args.samples}' if args.antialias == 'msaa' else ''} (pyrender: always msaa x4), "
          f"mesh {model.render_mean.shape[0]} vertices / {len(model.faces)} triangles, "
          f"{os.cpu_count()} CPUs, load average {load_text()}")
    for backend in args.backends:
        r = bench(backend, model, alpha, wav, (w, h), args.fps, args.shading, args.antialias,
                  args.samples, args.repeat, args.pipelines)
        print(f"{backend:9s} render alone {r['render']:7.1f} frames/s ({r['cpu_render']:.1f} ms "
              f"CPU a frame)   encode alone {r['encode']:7.1f} frames/s "
              f"({r['cpu_encode']:.1f} ms CPU a frame)   mp4 {r['bytes'] / 1e6:.2f} MB")
        for name, runs in r["runs"].items():
            fps_median = statistics.median(x[0] for x in runs)
            each = ", ".join(f"{f:.1f} (load {ld:.1f}, {h} helpers)" for f, _, ld, h in runs)
            cpu_median = statistics.median(x[1] for x in runs)
            print(f"{'':9s} end2end {name:8s} median {fps_median:7.1f} frames/s = "
                  f"{fps_median / args.fps:.2f}x real time; runs: {each} frames/s; "
                  f"{cpu_median:.1f} ms CPU a frame, {cpu_median * fps_median / 1000:.2f} cores "
                  f"busy on average (2 idle cores: at most "
                  f"{2000 / cpu_median:.0f} frames/s = {2000 / cpu_median / args.fps:.1f}x); "
                  f"mp4 {r['sizes'][name] / 1e6:.2f} MB")
        first = alpha[:round(args.fps)]
        short = short_video(model, first, wav, (w, h), args.fps, backend)
        print(f"{'':9s} a {len(first) / args.fps:g} s video end to end (median of 5, "
              f"alternating): old {short['old']:.3f} s, new {short['new']:.3f} s "
              f"(load {load_text()})")
        sys.stdout.flush()
    for seconds in args.memory_seconds:
        load = load_text()
        out = subprocess.run([sys.executable, __file__, "--memory-child", str(seconds),
                              "--memory-size", args.memory_size, "--fps", str(args.fps)],
                             capture_output=True, text=True, check=True)
        peak, child, elapsed, size = out.stdout.split()[-4:]
        print(f"memory: {seconds:g} s of speech at {args.memory_size} end to end: peak RSS "
              f"{float(peak):.1f} MB (largest child, a render helper or ffmpeg: "
              f"{float(child):.1f} MB), {float(elapsed):.1f} s, mp4 {int(size) / 1e6:.2f} MB "
              f"(load average before: {load})")
        sys.stdout.flush()
    return 0


def load_text() -> str:
    """The 1, 5 and 15 minute load averages."""
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


if __name__ == "__main__":
    sys.exit(main())
