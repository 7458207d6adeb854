"""Print how well the 52 ARKit blendshapes express festvis's head motion on the test sentences.

For every ``.pho`` in ``tests/data`` (and each coarticulation model asked for) the curves are
fitted with :func:`festvis.export.arkit.fit_arkit` (weights in 0..1, bounded least squares)
and the per-frame fitting error is summarised: mean and largest per-frame RMS over the
head's points, and the largest single point distance (mm). Also prints which ARKit shapes
the fit used, where each came from (a MakeHuman face unit or a generator gesture) and how far
they went. ``--shapes generator`` fits with the articulatory generator's 12 gestures alone
(what festvis used before the face units), for comparison.

Usage::

    python scripts/report_arkit_fit.py [--coarticulation cohen-massaro spline]
                                       [--shapes bundled|generator]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from festvis.curves import compute_curves
from festvis.export.arkit import ARKIT_NAMES, fit_arkit, generator_shapes, shapes_for
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coarticulation", nargs="+", default=["cohen-massaro", "spline"])
    parser.add_argument("--shapes", choices=("bundled", "generator"), default="bundled",
                        help="the head's shapes (face units + fallbacks, the default) or the "
                             "generator's gestures alone")
    args = parser.parse_args()
    model = load_model()
    shapes = shapes_for(model)  # also checks that the model is the bundled head
    if args.shapes == "generator":
        shapes = generator_shapes()
    print(f"ARKit shapes: {shapes.source}")
    print(f"active: {int(shapes.active.sum())} of {len(ARKIT_NAMES)}: " + ", ".join(
        f"{n} ({o})" for n, a, o in zip(ARKIT_NAMES, shapes.active, shapes.origin, strict=True)
        if a))
    print(f"{'sentence':32s} {'model':14s} {'frames':>6s} {'mean RMS':>9s} {'max RMS':>8s} "
          f"{'max point':>9s}  (mm)")
    overall = []
    used = np.zeros(len(ARKIT_NAMES))
    for pho in sorted(DATA.glob("*.pho")):
        utt = canonicalize(read(str(pho)))
        for name in args.coarticulation:
            curves = compute_curves(utt, model, coarticulation=name, fps=25.0)
            fit = fit_arkit(model, curves.alpha, curves.times, shapes)
            overall.append(fit.rms_mm)
            used = np.maximum(used, fit.weights.max(axis=0))
            print(f"{pho.stem:32s} {name:14s} {curves.n_frames:6d} {fit.rms_mm.mean():9.3f} "
                  f"{fit.rms_mm.max():8.3f} {fit.max_mm.max():9.2f}")
    allrms = np.concatenate(overall)
    print(f"all frames: {len(allrms)}; per-frame RMS error mean {allrms.mean():.3f} mm, "
          f"median {np.median(allrms):.3f} mm, max {allrms.max():.3f} mm")
    print("largest weight per active shape: " + ", ".join(
        f"{n} {u:.2f}" for n, u, a in zip(ARKIT_NAMES, used, shapes.active, strict=True) if a))


if __name__ == "__main__":
    main()
