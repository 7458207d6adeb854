"""``festvis build-model``: turn a viseme corpus (text import format) into a model file.

The corpus format is documented in :mod:`festvis.model.corpus_io` and in the README. Guided
PCA (paper eqs. 1-7) finds the six parameters; the command prints the variance each explains
and the reconstruction error of the visemes.
"""

from __future__ import annotations

import argparse

NAME = ("build-model",)
HELP = "build an articulatory model from a viseme corpus (guided PCA)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add CORPUS and -o MODEL."""
    parser.add_argument("corpus", metavar="CORPUS",
                        help="corpus directory (with corpus.toml) or its corpus.toml")
    parser.add_argument("-o", "--output", required=True, metavar="MODEL",
                        help="model file to write (.npz)")
    parser.add_argument("--report", metavar="JSON", default=None,
                        help="also write a JSON report (variance explained, errors per viseme, "
                             "parameter-measure correlations)")


def run(args: argparse.Namespace) -> int:
    """Read the corpus, run guided PCA, write the model."""
    import contextlib
    import json
    from pathlib import Path

    import numpy as np

    from ..errors import UsageError
    from ..fileio import atomic_path, write_text_atomic
    from ..model.build import DELAUNAY, build_model
    from ..model.corpus_io import read_corpus
    from ..model.modelfile import check_model_path, save_model
    from ..model.report import model_report

    check_model_path(args.output)
    if args.report and Path(args.report).suffix.lower() != ".json":
        raise UsageError(f"{args.report}: the report is written as a .json file")
    corpus = read_corpus(args.corpus)
    model, result = build_model(corpus)
    rep = model_report(model, result)
    with contextlib.ExitStack() as stack:
        # The report goes to its temporary name first and into place just before the
        # model: a failure in either leaves neither file.
        out = stack.enter_context(atomic_path(args.output))
        if args.report:
            report = stack.enter_context(atomic_path(args.report))
            write_text_atomic(report, json.dumps(rep, indent=2, sort_keys=True) + "\n")
        save_model(model, out)
    if not args.quiet:
        ve = result.variance_explained
        print(f"{args.output}: {len(model.viseme_labels)} visemes, {model.n_points} points")
        print("variance explained: " + ", ".join(
            f"{n} {v:.1%}" for n, v in zip(model.PARAMS, ve, strict=True))
            + f"; total {ve.sum():.1%}")
        worst = int(np.argmax(result.rms_error_mm))
        print(f"reconstruction RMS error: mean {result.rms_error_mm.mean():.2f} mm, max "
              f"{result.rms_error_mm.max():.2f} mm ({model.viseme_labels[worst]})")
        how = str(model.metadata.get("render_mesh", ""))
        if how:
            print(f"render mesh: {how}")
        if how == DELAUNAY:
            print("note: the render mesh is the corpus's points triangulated, untextured, with "
                  "no oral cavity or teeth: an open mouth shows the background; give the "
                  "corpus a triangles file (and a texture), or name its points as the bundled "
                  "head does to drive the bundled head's mesh")
        if not model.landmarks:
            print("note: the corpus names no [landmarks]; the geometric measures are unavailable")
    return 0
