"""``festvis model info``: what a model is, where it comes from and what its parameters mean."""

from __future__ import annotations

import argparse

NAME = ("model", "info")
HELP = "describe a model: source, parameters, variance explained, visemes, measures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add MODEL, --json, --visemes."""
    parser.add_argument("model", nargs="?", default=None, metavar="MODEL",
                        help="model file (default: the bundled generic head)")
    parser.add_argument("--json", action="store_true", help="print the full report as JSON")
    parser.add_argument("--visemes", action="store_true",
                        help="list every viseme with its parameters, error and measures")


def run(args: argparse.Namespace) -> int:
    """Print the model description."""
    import json

    import numpy as np

    from ..model import load_model
    from ..model.measures import MEASURES
    from ..model.report import model_report

    model = load_model(args.model)
    rep = model_report(model)
    if args.json:
        print(json.dumps(rep, indent=2, sort_keys=True))
        return 0
    md = model.metadata
    name = args.model or "bundled generic head"
    print(f"model:      {name}")
    print(f"source:     {md.get('source', '') or '(not given)'}")
    synthetic = "yes - generated, not measured on a speaker" if model.synthetic else "no"
    print(f"synthetic:  {synthetic}")
    for part, text in sorted((md.get("licence") or {}).items()):
        print(f"licence:    {part}: {text}")
    print(f"format:     festvis-model v{md.get('format_version')}, built by festvis "
          f"{md.get('festvis_version', '?')}; units {md.get('units', 'cm')}, origin nose root")
    groups = ", ".join(f"{g} {len(i)}" for g, i in sorted(model.groups.items()))
    print(f"points:     {model.n_points} ({groups})")
    print(f"render:     {model.n_vertices} vertices, {len(model.faces)} triangles, texture "
          f"{model.texture.shape[1]}x{model.texture.shape[0]}")
    rig = model.tongue_rig
    print("tongue:     " + ("neutral (no tongue rig: the tongue moves with the jaw only)"
                            if rig is None else
                            f"{len(rig.channels)} channels ({' '.join(rig.channels)}, mm) on "
                            f"{len(rig.vertices)} vertices"))
    print("parameters (guide group, variance explained):")
    for p, v in zip(model.PARAMS, model.variance_explained, strict=True):
        print(f"  {p:6s} {model.guides[p]:8s} {v:6.1%}")
    print(f"  total           {np.sum(model.variance_explained):6.1%}")
    e = model.rms_error_mm
    print(f"reconstruction RMS error per viseme: mean {e.mean():.2f} mm, max {e.max():.2f} mm "
          f"({model.viseme_labels[int(np.argmax(e))]})")
    if "correlations" in rep:
        print("correlation of each parameter with the measures (r, over the visemes):")
        cols = list(rep["correlations"][model.PARAMS[0]])
        short = [m.replace("_mm", "").replace("lowerlip_teeth", "lowerlip-teeth") for m in cols]
        print("  " + " " * 7 + " ".join(f"{s[:14]:>14s}" for s in short))
        for p in model.PARAMS:
            print(f"  {p:6s} " + " ".join(f"{rep['correlations'][p][m]:14.2f}" for m in cols))
    else:
        print(f"measures: unavailable ({rep['measures_unavailable']})")
    gestures = md.get("generator_gesture_correlations")
    if gestures:
        print("correlation of each parameter with the synthetic generator's gestures (r):")
        cols = list(gestures[model.PARAMS[0]])
        print("  " + " " * 7 + " ".join(f"{c[:14]:>14s}" for c in cols))
        for p in model.PARAMS:
            print(f"  {p:6s} " + " ".join(f"{gestures[p].get(c, float('nan')):14.2f}"
                                          for c in cols))
    print(f"visemes ({len(model.viseme_labels)}): {' '.join(model.viseme_labels)}")
    if args.visemes:
        cols = ["viseme", *model.PARAMS, "rms_mm", *(MEASURES if "measures_mm" in rep else ())]
        print("\t".join(cols))
        for i, lab in enumerate(model.viseme_labels):
            row = [lab, *(f"{a:.3f}" for a in model.viseme_alpha[i]), f"{e[i]:.2f}"]
            if "measures_mm" in rep:
                row += [f"{rep['measures_mm'][lab][m]:.1f}" for m in MEASURES]
            print("\t".join(row))
    return 0
