"""Benchmark: the fixed cost of one ``render_curves`` call, and a short item end to end.

A batch renders one short stimulus after another in the same worker process, so what
each call spends before its first frame (framing the camera, making the renderer, the
texture and its mipmaps) counts once per item. This script measures, in one process:

* setup    -- ``model_scene`` + ``create_renderer`` + one frame + close, repeated after
  a first (cold) call;
* item     -- ``render_curves`` of a 3.00 s utterance (75 frames at 25 fps, the .pho of
  "Guten Tag, wie geht es Ihnen?" with its final pause lengthened) to an MP4 without
  sound, from the second call on.

Run::

    python scripts/bench_render_setup.py [--size 320x240] [--repeat 5]

Wall-clock seconds (minimum and median of the repeats) on a machine that may be shared
(the load average is printed); nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

PHO = Path(__file__).resolve().parent.parent / "tests" / "data" / "guten_tag_wie_geht_es_ihnen.pho"


def three_second_pho(folder: Path) -> Path:
    """The test utterance with its last pause lengthened so that it lasts 3.00 s."""
    lines = PHO.read_text().splitlines()
    total = sum(int(ln.split()[1]) for ln in lines if ln.strip() and not ln.startswith(";"))
    for i in range(len(lines) - 1, -1, -1):
        if lines[i].strip() and not lines[i].startswith(";"):
            label, ms, *rest = lines[i].split()
            lines[i] = " ".join([label, str(int(ms) + 3000 - total), *rest])
            break
    out = folder / "item3s.pho"
    out.write_text("\n".join(lines) + "\n")
    return out


def timed(fn, repeat: int) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="320x240", help="frame size WxH (default 320x240)")
    parser.add_argument("--repeat", type=int, default=5, help="repeats of each measurement")
    args = parser.parse_args()
    size = tuple(int(x) for x in args.size.lower().split("x"))

    from festvis.curves import compute_curves
    from festvis.model import load_model
    from festvis.phonesets import canonicalize
    from festvis.readers import read
    from festvis.render import RenderOptions, model_scene, render_curves
    from festvis.render.base import create_renderer

    tmp = Path(tempfile.mkdtemp(prefix="bench-render-setup-"))
    model = load_model()
    utt = canonicalize(read(three_second_pho(tmp)))
    curves = compute_curves(utt, model, fps=25.0)
    options = RenderOptions(size=size)

    def setup() -> None:
        with create_renderer(model_scene(model, options)) as renderer:
            renderer.render(model.render_mean)

    def item() -> None:
        render_curves(curves, model, tmp / "item.mp4", size=size, quiet=True)

    print(f"load average {os.getloadavg()[0]:.2f}; {size[0]}x{size[1]}; item "
          f"{utt.end:.2f} s, {len(curves.alpha)} frames")
    t0 = time.perf_counter()
    setup()
    print(f"setup, first call of the process: {time.perf_counter() - t0:.3f} s")
    lo, med = timed(setup, args.repeat)
    print(f"setup, later calls: min {lo:.3f} s, median {med:.3f} s")
    item()
    lo, med = timed(item, max(1, args.repeat // 2 + 1))
    print(f"render_curves 3-s item, later calls: min {lo:.3f} s, median {med:.3f} s")


if __name__ == "__main__":
    main()
