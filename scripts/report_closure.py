#!/usr/bin/env python3
"""Print the lip closure of every bilabial and the lip-teeth contact of every labiodental.

For each test utterance (``tests/data`` mama, oma, abend, lampe, guten_tag...; espeak-ng's "Mama
baut eine Mauer", "Peter bringt Milch um acht" and, for f and v, "Vier Affen
fahren Wagen"; Festival's kal voice "Bob may pay me a bomb." when Festival is
installed), each coarticulation model and each
frame rate, the curves are computed as ``festvis curves`` computes them (bundled
generic head, viseme map ``--map``) and measured at the video frames:

1. for every p, b, m: the *largest* lip aperture (mm) over the frames whose time
   ``k / fps`` lies in the segment ``[start, end)`` -- the lips are closed during
   the whole occlusion where it is at most 1 mm;
2. for every f, v: the largest lower-lip-to-upper-teeth distance (mm) over its
   frames (contact where it is at most 1.8 mm, the README's figure), and the corpus
   target's own value.

Usage::

    python scripts/report_closure.py [--map default] [--fps 25 30 100]
        [--models spline pchip ...]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from festvis.coarticulation import BUILTIN
from festvis.curves import compute_curves
from festvis.model import load_model, measure_alpha
from festvis.phonesets import canonicalize
from festvis.readers import read

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
PHO = ["mama.pho", "oma.pho", "abend.pho", "lampe.pho", "guten_tag_wie_geht_es_ihnen.pho"]
ESPEAK = ["Mama baut eine Mauer", "Peter bringt Milch um acht", "Vier Affen fahren Wagen"]
FESTIVAL = "Bob may pay me a bomb."
BILABIALS = ("p", "b", "m")
LABIODENTALS = ("f", "v")


def utterances() -> list[tuple[str, object]]:
    """(name, canonical utterance) of every test utterance that can be made here."""
    out = [(name.removesuffix(".pho"), canonicalize(read(DATA / name))) for name in PHO]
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
        print(f"(no Festival utterance: {exc})")
    return out


def frames_in(times: np.ndarray, seg) -> np.ndarray:
    """Indices of the frames whose time lies in ``[seg.start, seg.end)``."""
    return np.flatnonzero((times >= seg.start - 1e-9) & (times < seg.end - 1e-9))


def worst(utt, model, coart: str, fps: float, vmap: str, phones, measure: str):
    """[(segment, largest ``measure`` over its frames or nan if it has none)]."""
    curves = compute_curves(utt, model, viseme_map=vmap, coarticulation=coart, fps=fps)
    values = curves.measures()[measure]
    rows = []
    for seg in utt.segments:
        if seg.phone in phones:
            k = frames_in(curves.times, seg)
            rows.append((seg, float(values[k].max()) if len(k) else float("nan")))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="default", help="viseme map (default: default)")
    ap.add_argument("--fps", type=float, nargs="+", default=[25.0, 30.0, 100.0])
    ap.add_argument("--models", nargs="+", default=sorted(BUILTIN))
    args = ap.parse_args()
    model = load_model()
    utts = utterances()
    for title, phones, measure, limit in (
            ("largest lip aperture (mm) in the frames of each bilabial", BILABIALS,
             "lip_aperture_mm", 1.0),
            ("largest lower-lip-to-teeth distance (mm) in the frames of each labiodental",
             LABIODENTALS, "lowerlip_teeth_mm", 1.8)):
        print(f"{title}, map {args.map!r} (limit {limit:g} mm; * = over it)")
        for fps in args.fps:
            print(f"  {fps:g} fps")
            print(f"    {'utterance':<28} {'ph':<3} {'start':>6} "
                  + " ".join(f"{m:>13}" for m in args.models))
            table = {m: [] for m in args.models}
            for _name, utt in utts:
                for m in args.models:
                    table[m].append(worst(utt, model, m, fps, args.map, phones, measure))
            for i, (name, _utt) in enumerate(utts):
                for j, (seg, _v) in enumerate(table[args.models[0]][i]):
                    cells = []
                    for m in args.models:
                        v = table[m][i][j][1]
                        cells.append(f"{v:>12.2f}{'*' if v > limit else ' '}")
                    print(f"    {name[:28]:<28} {seg.phone:<3} {seg.start:>6.3f} "
                          + " ".join(cells))
        if phones is LABIODENTALS:
            for label in ("afa", "ifi", "ufu", "9f9", "ava", "ivi", "uvu", "9v9"):
                d = measure_alpha(model, model.alpha_of(label)[None])[measure][0]
                print(f"    corpus target /{label}/: {d:.2f} mm")
        print()


if __name__ == "__main__":
    main()
