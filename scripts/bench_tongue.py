#!/usr/bin/env python3
"""Benchmark: what the tongue channels cost the render, the bundled head with and without its rig.

The same curves (``tests/data/guten_tag_wie_geht_es_ihnen.pho`` repeated to ``--seconds``,
the bundled head, the default coarticulation model) are rendered end to end (segments to
MP4, 640x480, 25 fps, one rendering process) by the bundled head with its tongue rig (10
channels: the six parameters and the four tongue channels) and by the same head without it
(6 channels, the neutral tongue), alternately, ``--repeat`` times each; the median wall
time and CPU time per frame (this process, its threads and ffmpeg) are printed with the load
average. Also the per-frame cost of the vertices and normals alone (the part the channels
change: one matrix product, and the normals' quadratic form with 66 instead of 28 terms).
Nothing is asserted.

Run::

    python scripts/bench_tongue.py [--seconds 8] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

from festvis.curves import compute_curves
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read
from festvis.render.animate import RenderOptions, mesh_normals, render_animation
from festvis.segments import Segment

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def long_utterance(seconds: float):
    utt = canonicalize(read(str(DATA / "guten_tag_wie_geht_es_ihnen.pho")))
    segs, shift = [], 0.0
    while shift < seconds:
        segs += [dataclasses.replace(s, start=s.start + shift, end=s.end + shift)
                 for s in utt.segments]
        shift += utt.duration
    segs = [s for s in segs if s.start < seconds]
    segs[-1] = dataclasses.replace(segs[-1], end=seconds)
    return dataclasses.replace(utt, segments=[Segment(s.label, s.start, s.end, s.phone)
                                              for s in segs])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rigged = load_model()
    neutral = dataclasses.replace(rigged, tongue_rig=None)
    utt = long_utterance(args.seconds)
    curves = compute_curves(utt, rigged)
    heads = {"tongue rig (10 channels)": rigged, "no rig (6 channels)": neutral}
    for name, head in heads.items():
        ch = curves.channels(head)
        normals = mesh_normals(head)
        t0 = time.perf_counter()
        for k in range(len(ch)):
            head.render_vertices(ch[k:k + 1])
            normals(ch[k])
        per = (time.perf_counter() - t0) / len(ch) * 1000
        print(f"{name:26s} vertices + normals: {per:.2f} ms a frame")
    times: dict[str, list[tuple[float, float]]] = {n: [] for n in heads}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            for name, head in heads.items():
                load = os.getloadavg()[0]
                c0, w0 = _cpu(), time.perf_counter()
                render_animation(head, curves.channels(head), curves.fps,
                                 Path(tmp) / "out.mp4", segments_end=utt.end,
                                 options=RenderOptions(size=(640, 480)), quiet=True,
                                 processes=1)
                wall, cpu = time.perf_counter() - w0, _cpu() - c0
                times[name].append((wall, cpu))
                print(f"  {name:26s} {curves.n_frames / wall:6.1f} frames/s, "
                      f"{cpu / curves.n_frames * 1000:5.1f} ms CPU a frame (load {load:.2f})")
    print(f"end to end, {curves.n_frames} frames, median of {args.repeat}:")
    for name, runs in times.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        print(f"{name:26s} {curves.n_frames / wall:6.1f} frames/s, "
              f"{cpu / curves.n_frames * 1000:5.1f} ms CPU a frame")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
