"""Build the bundled generic head, festvis/assets/generic_head.npz (deterministic).

The head is synthetic: a procedural head surface and an articulatory generator driven by the
per-viseme targets in festvis/model/generic/viseme_targets.toml make a corpus of the paper's
visemes, and guided PCA turns that corpus into the model, exactly as ``festvis build-model``
does for a measured corpus. Running this script twice gives the same bytes.

Usage::

    python scripts/build_generic_head.py [-o festvis/assets/generic_head.npz]
                                         [--corpus-out DIR] [--check]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from festvis.model.generic.head import build_generic_head  # noqa: E402
from festvis.model.modelfile import model_bytes  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default=None,
                        help="the model file to write (default: the packaged "
                        "festvis/assets/generic_head.npz, except with --corpus-out alone)")
    parser.add_argument("--corpus-out", help="write the synthetic corpus in the text import "
                        "format to this directory; alone, it leaves the packaged model as it "
                        "is (add -o to write a model too)")
    parser.add_argument("--check", action="store_true",
                        help="do not write; exit 1 if the output file differs from a fresh build")
    args = parser.parse_args(argv)
    model, result, parts = build_generic_head()
    data = model_bytes(model)
    out = Path(args.output or REPO / "festvis" / "assets" / "generic_head.npz")
    write_model = args.output is not None or not args.corpus_out
    digest = hashlib.sha256(data).hexdigest()
    if args.check:
        same = out.is_file() and out.read_bytes() == data
        print(f"{out}: {'up to date' if same else 'DIFFERS from a fresh build'} ({digest[:16]})")
        return 0 if same else 1
    from festvis.fileio import write_bytes_atomic

    if write_model:
        write_bytes_atomic(out, data)
    if args.corpus_out:
        from festvis.model.corpus_io import write_corpus

        write_corpus(parts["corpus"], args.corpus_out)
        print(f"wrote the corpus to {args.corpus_out}")
        if not write_model:
            print(f"{out} left as it is (give -o to write the model as well)")
    ve = result.variance_explained
    if write_model:
        print(f"wrote {out} ({len(data)} bytes, sha256 {digest[:16]})")
    print(f"points {model.n_points}, visemes {len(model.viseme_labels)}, render vertices "
          f"{model.n_vertices}, faces {len(model.faces)}")
    print("variance explained: " + ", ".join(f"{n} {v:.1%}" for n, v in
                                             zip(model.PARAMS, ve, strict=True))
          + f"; total {ve.sum():.1%}")
    print(f"reconstruction RMS error per viseme: max {result.rms_error_mm.max():.2f} mm, "
          f"mean {result.rms_error_mm.mean():.2f} mm")
    corr = model.metadata["generator_gesture_correlations"]
    print("correlation of each parameter with the generator's gestures (r over the corpus):")
    names = list(corr[model.PARAMS[0]])
    print("       " + " ".join(f"{n.replace('_mm', '').replace('_deg', ''):>12s}" for n in names))
    for p in model.PARAMS:
        print(f"{p:6s} " + " ".join(f"{corr[p][n]:12.2f}" for n in names))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
