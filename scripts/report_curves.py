#!/usr/bin/env python3
"""Print the figures behind the curve tests: lip closure, spline overshoot, anticipatory rounding.

For the test utterances in ``tests/data`` and the bundled generic head (or
``--model``):

1. the smallest lip aperture (mm) within every p, b, m for each coarticulation
   model (the lips close where it is at most 1 mm);
2. where the ``spline`` leaves the range of the corpus visemes, and by how much
   (parameters in alpha units, measures in mm), for both viseme maps;
3. in "Stuhl" and "Strumpf": how many ms before the rounded vowel's onset the
   lip protrusion starts to rise (10 % and 50 % of its rise from rest) under
   each model, and when it first differs (by 10 % of the largest difference)
   from the same utterance with the unrounded vowel ("Stiel", "Strimpf").

Usage::

    python scripts/report_curves.py [--model MODEL] [--map default]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from festvis.coarticulation import BUILTIN, get_model
from festvis.curves import compute_curves, excursions
from festvis.model import load_model, measure_alpha
from festvis.phonesets import canonicalize
from festvis.readers import read
from festvis.visemes import select_targets

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
CONTROL = {"u:": "i:", "U": "I"}
RUNNING = ["mama.pho", "oma.pho", "abend.pho", "lampe.pho", "guten_tag_wie_geht_es_ihnen.pho"]


def dense(utt, model, coart, vmap, step=0.001):
    targets = select_targets(utt, vmap, 100.0, model)
    t = np.arange(0.0, utt.duration + step / 2, step)
    alpha = get_model(coart).trajectory(utt.segments, targets, t)
    return t, measure_alpha(model, alpha)


def rise_lead(t, prot, utt, vowel, fraction):
    base = prot[0]
    inside = (t >= vowel.start) & (t <= vowel.end)
    peak = prot[inside].max()
    level = base + fraction * (peak - base)
    k = np.flatnonzero(prot > level)
    return 1000 * (vowel.start - t[k[0]]), peak - base


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="model file (default: generic head)")
    ap.add_argument("--map", default="default", help="viseme map (default: default)")
    args = ap.parse_args()
    model = load_model(args.model)
    models = sorted(BUILTIN)

    print(f"1. smallest lip aperture (mm) within each bilabial, map {args.map!r}")
    print(f"   {'utterance':<32} {'phone':<5} {'start':>6}  "
          + " ".join(f"{m:>13}" for m in models))
    for name in RUNNING:
        utt = canonicalize(read(DATA / name))
        curves = {m: dense(utt, model, m, args.map) for m in models}
        for seg in utt.segments:
            if seg.phone in ("p", "b", "m"):
                cells = []
                for m in models:
                    t, meas = curves[m]
                    inside = (t >= seg.start) & (t <= seg.end)
                    cells.append(f"{meas['lip_aperture_mm'][inside].min():>13.2f}")
                print(f"   {name:<32} {seg.phone:<5} {seg.start:>6.3f}  " + " ".join(cells))

    print("\n2. where spline leaves the corpus range (100 fps frames)")
    for vmap in ("default", "paper"):
        for name in [*RUNNING, "guten_tag_paper.pho"]:
            utt = canonicalize(read(DATA / name))
            c = compute_curves(utt, model, viseme_map=vmap, coarticulation="spline", fps=100.0)
            exc = excursions(c)
            worst: dict[str, object] = {}
            for e in exc:
                if e.quantity not in worst or e.excess > worst[e.quantity].excess:
                    worst[e.quantity] = e
            if not worst:
                print(f"   {vmap:<8} {name:<32} within range")
                continue
            for q, e in sorted(worst.items()):
                unit = "mm" if q.endswith("_mm") else "alpha"
                n = sum(1 for x in exc if x.quantity == q)
                print(f"   {vmap:<8} {name:<32} {q:<18} {e.side} by {e.excess:7.3f} {unit:<5} "
                      f"at {e.peak_time:.2f} s ({e.phone}); {n} stretch(es); corpus range "
                      f"[{e.low:.2f}, {e.high:.2f}]")
        for coart in ("pchip", "linear", "cohen-massaro", "cosi", "ohman"):
            n = 0
            for name in RUNNING:
                utt = canonicalize(read(DATA / name))
                c = compute_curves(utt, model, viseme_map=vmap, coarticulation=coart, fps=100.0)
                n += sum(1 for e in excursions(c) if not e.quantity.endswith("_mm"))
            print(f"   {vmap:<8} {coart:<14} parameter excursions in the five utterances: {n}")

    print(f"\n3. anticipatory rounding, map {args.map!r}: protrusion rise before the vowel onset "
          "(ms; + = before)")
    for name, vowel_phone in (("stuhl.pho", "u:"), ("strumpf.pho", "U")):
        utt = canonicalize(read(DATA / name))
        vowel = next(s for s in utt.segments if s.phone == vowel_phone)
        for m in models:
            t, meas = dense(utt, model, m, args.map)
            lead10, rise = rise_lead(t, meas["lip_protrusion_mm"], utt, vowel, 0.1)
            lead50, _ = rise_lead(t, meas["lip_protrusion_mm"], utt, vowel, 0.5)
            # control: the same utterance with the unrounded vowel (Stiel, Strimpf); the
            # rounding is the difference between the two, its onset where that difference
            # first reaches 10 % of its largest value
            ctrl = utt.with_segments([replace(sg, phone=CONTROL[vowel_phone])
                                      if sg is vowel else sg for sg in utt.segments])
            _, cmeas = dense(ctrl, model, m, args.map)
            diff = meas["lip_protrusion_mm"] - cmeas["lip_protrusion_mm"]
            k = np.flatnonzero(diff > 0.1 * diff.max())[0]
            print(f"   {name:<12} {vowel_phone:<3} onset {vowel.start:.3f} s  {m:<14} "
                  f"10%: {lead10:6.0f} ms  50%: {lead50:6.0f} ms  (rise {rise:.1f} mm)  "
                  f"with {CONTROL[vowel_phone]} instead: {1000 * (vowel.start - t[k]):4.0f} ms "
                  f"(max difference {diff.max():.1f} mm)")


if __name__ == "__main__":
    main()
