"""Benchmark ``festvis compare`` and ``festvis fit``: wall time of each stage, printed.

Usage::

    python scripts/bench_compare.py [PHO] [--video] [--refs N]

Times the comparison (curves, measures, analysis) of the models, the report
writing without video, the side-by-side video (with ``--video``), and a fit of
two tied cohen-massaro groups to N reference utterances made from the real
MBROLA files in ../shared/realdata/pho.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REALDATA = REPO.parent / "shared" / "realdata" / "pho"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("pho", nargs="?", default=str(REALDATA / "mbrolav_de1_w9.pho"))
    ap.add_argument("--models", default="spline,pchip,cohen-massaro,ohman")
    ap.add_argument("--video", action="store_true")
    ap.add_argument("--refs", type=int, default=6)
    args = ap.parse_args()

    from festvis.cli import main as festvis
    from festvis.commands._common import load_input
    from festvis.compare.comparison import compare
    from festvis.compare.models import parse_models
    from festvis.compare.report import write_report
    from festvis.model import load_model

    ns = argparse.Namespace(input=args.pho, format=None, tier=None, phoneset=None,
                            unknown="error")
    head = load_model()
    utt = load_input(ns)
    specs = parse_models(args.models)
    print(f"utterance {Path(args.pho).name}: {len(utt.segments)} segments, "
          f"{utt.duration:.2f} s; models {args.models}")
    t0 = time.perf_counter()
    comp = compare(utt, head, specs, fps=25.0)
    t1 = time.perf_counter()
    print(f"compare (curves + measures + analysis, {len(specs)} models): {t1 - t0:.3f} s")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        write_report(comp, Path(tmp) / "rep", video=False)
        t1 = time.perf_counter()
        print(f"report without video (plots, tables, page): {t1 - t0:.3f} s")
        if args.video:
            t0 = time.perf_counter()
            write_report(comp, Path(tmp) / "rep", video=True, quiet=True)
            t1 = time.perf_counter()
            n = round(utt.duration * 25)
            print(f"report with video ({n} frames x {len(specs)} heads at 320x240): "
                  f"{t1 - t0:.3f} s")
        refs = Path(tmp) / "refs"
        refs.mkdir()
        files = sorted(p for p in REALDATA.glob("mbrolav_de*.pho"))[: args.refs]
        for p in files:
            shutil.copy(p, refs / p.name)
            festvis(["-q", "curves", str(refs / p.name), "--coarticulation", "cohen-massaro",
                     "--param", "cutoff=6", "-o", str(refs / (p.stem + ".csv"))])
        t0 = time.perf_counter()
        festvis(["-q", "fit", str(refs), "--fit", "bilabial.a.*", "--fit",
                 "rounded_vowel.theta_anticipatory.*", "--tie", "-o",
                 str(Path(tmp) / "fit.toml")])
        t1 = time.perf_counter()
        print(f"fit (2 tied groups, {len(files)} utterances): {t1 - t0:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
