#!/usr/bin/env python3
"""Print how every coarticulation model moves the lips and the jaw, as a Markdown table.

For each sentence of the test set (``tests/data/*.pho``, the minimal pairs in
``tests/data/pairs/``, espeak-ng's "Mama baut eine Mauer", "Peter bringt Milch um
acht", "Vier Affen fahren Wagen", and Festival's kal voice "Bob may pay me a bomb."
when Festival is installed) and each built-in model, the curves are computed as
``festvis curves`` computes them (bundled head, default map, kinematic limits and
German rounding lead on) at 100 frames/s, and the table gives:

- for each measure (lip aperture, width, protrusion, jaw opening): peak velocity
  (mm/s), peak acceleration (m/s²) and the largest 10 ms step (mm), as ``v / a / step``;
- the rounding lead (ms): for each rounded vowel, how long before its onset the lip
  protrusion departs from that of the same sentence with the vowel unrounded
  (:func:`festvis.coarticulation.rounding.rounding_lead`), the largest over the
  sentence's rounded vowels;
- closure: bilabials (p b m, and the first half of pf) whose every frame (at 25, 30
  and 100 frames/s) has a lip aperture of at most 1 mm, of all bilabials; contact: the same for f v
  with the lower lip within 2 mm of the teeth.

Usage::

    python scripts/report_motion.py [--raw] [--models spline cohen-massaro ...]

``--raw`` reports the models' own trajectories (no kinematic limits, no rounding
lead) for comparison.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from festvis.coarticulation import BUILTIN
from festvis.coarticulation.rounding import rounded_vowels, rounding_lead, unrounded
from festvis.curves import compute_curves
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
ESPEAK = ["Mama baut eine Mauer", "Peter bringt Milch um acht", "Vier Affen fahren Wagen"]
FESTIVAL = "Bob may pay me a bomb."
MEASURES = [("lip_aperture_mm", "aperture"), ("lip_width_mm", "width"),
            ("lip_protrusion_mm", "protrusion"), ("jaw_opening_mm", "jaw")]
FPS = 100.0
CLOSURE_FPS = (25.0, 30.0, 100.0)


def sentences() -> list[tuple[str, object]]:
    """(name, canonical utterance) of every test sentence that can be made here."""
    out = [(p.stem, canonicalize(read(p))) for p in sorted(DATA.glob("*.pho"))]
    out += [(f"pairs/{p.stem}", canonicalize(read(p)))
            for p in sorted((DATA / "pairs").glob("*.pho"))]
    from festvis.tts.espeak import synthesize

    for text in ESPEAK:
        utt, wav = synthesize(text)
        wav.unlink(missing_ok=True)
        out.append((text, canonicalize(utt, "espeak_de")))
    try:
        from festvis.tts.festival import run_festival

        with tempfile.TemporaryDirectory() as tmp:
            run = run_festival(FESTIVAL, tmp, voice="kal_diphone")
            out.append((FESTIVAL, canonicalize(run.utterance)))
    except Exception as exc:  # Festival is optional here
        print(f"(Festival not used: {type(exc).__name__}: {exc})")
    return out


def kinematics(values: np.ndarray, fps: float) -> tuple[float, float, float]:
    """Peak velocity (mm/s), peak acceleration (m/s²), largest step (mm)."""
    step = np.abs(np.diff(values))
    acc = np.abs(np.diff(values, 2)) * fps ** 2 / 1000.0
    return float(step.max() * fps), float(acc.max() if len(acc) else 0.0), float(step.max())


def frames_in(times: np.ndarray, seg) -> np.ndarray:
    """Frames in ``[start, end)``; for pf only its first half, the p closure (the
    second half is the f constriction)."""
    end = 0.5 * (seg.start + seg.end) if seg.phone == "pf" else seg.end
    return np.flatnonzero((times >= seg.start - 1e-9) & (times < end - 1e-9))


def held_count(utt, model, coart, options, phones, measure, limit) -> tuple[int, int]:
    """(segments held in every frame at every rate, segments) for ``phones``."""
    segs = [s for s in utt.segments if s.phone in phones]
    ok = np.ones(len(segs), dtype=bool)
    for fps in CLOSURE_FPS:
        c = compute_curves(utt, model, coarticulation=coart, fps=fps, **options)
        values = c.measures()[measure]
        for i, seg in enumerate(segs):
            k = frames_in(c.times, seg)
            if len(k) and values[k].max() > limit:
                ok[i] = False
    return int(ok.sum()), len(segs)


def lead_ms(utt, model, coart, options, curves) -> float | None:
    """Largest rounding lead (ms) over the sentence's rounded vowels, or None."""
    leads = []
    prot = curves.measures()["lip_protrusion_mm"]
    for i in rounded_vowels(utt.segments):
        spread = replace(utt, segments=unrounded(utt.segments, [i]))
        other = compute_curves(spread, model, coarticulation=coart, fps=FPS, **options)
        lead = rounding_lead(curves.times, prot, other.measures()["lip_protrusion_mm"],
                             utt.segments[i].start)
        if np.isfinite(lead):
            leads.append(1000.0 * lead)
    return max(leads) if leads else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--raw", action="store_true",
                        help="the models' own trajectories: no kinematic limits, no lead")
    parser.add_argument("--models", nargs="+", default=sorted(BUILTIN))
    args = parser.parse_args()
    options = {"kinematics": None, "rounding_lead": None} if args.raw else {}
    model = load_model()
    head = ["sentence", "model", *(f"{label} v/a/step" for _, label in MEASURES),
            "lead ms", "closure", "contact"]
    print(f"Motion at {FPS:g} frames/s ({'raw models' if args.raw else 'as festvis shows it'};"
          " v in mm/s, a in m/s², step in mm per 10 ms)\n")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    worst = {label: 0.0 for _, label in MEASURES}
    for name, utt in sentences():
        for coart in args.models:
            c = compute_curves(utt, model, coarticulation=coart, fps=FPS, **options)
            meas = c.measures()
            cells = []
            for key, label in MEASURES:
                v, a, step = kinematics(meas[key], FPS)
                worst[label] = max(worst[label], step)
                cells.append(f"{v:.0f} / {a:.1f} / {step:.2f}")
            lead = lead_ms(utt, model, coart, options, c)
            closed = held_count(utt, model, coart, options, ("p", "b", "m", "pf"),
                                "lip_aperture_mm", 1.0)
            contact = held_count(utt, model, coart, options, ("f", "v"),
                                 "lowerlip_teeth_mm", 2.0)
            print(f"| {name} | {coart} | " + " | ".join(cells)
                  + f" | {'-' if lead is None else f'{lead:.0f}'}"
                  + f" | {closed[0]}/{closed[1]} | {contact[0]}/{contact[1]} |")
    print("\nlargest 10 ms step over all sentences and models (mm): "
          + ", ".join(f"{label} {value:.2f}" for label, value in worst.items()))


if __name__ == "__main__":
    main()
