"""``festvis fit``: fit a coarticulation model's parameters to reference trajectories.

Each reference utterance is a segmentation file and a CSV of parameters or
measures over time with the same name stem (see :mod:`festvis.compare.refset`).
Some utterances are held out; the fit minimises the squared error over the
others (bounded least squares) and the error before and after is reported on
both. The result is a parameter file that ``festvis compare --models
NAME@FILE`` and ``festvis curves --param params=FILE`` read back.
"""

from __future__ import annotations

import argparse
import sys

from ._common import FORMAT_CHOICES, add_head_argument, add_renamed

NAME = ("fit",)
HELP = "fit a coarticulation model's parameters to reference trajectories (least squares)"


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 <= v < 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1), got {text}")
    return v


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("references", nargs="+", metavar="REFERENCE",
                        help="reference utterances: directories of NAME.<segmentation> + "
                             "NAME.csv pairs, segmentation files (NAME.csv beside them) or "
                             "reference CSV files (their segmentation beside them)")
    parser.add_argument("--coarticulation", default="cohen-massaro", metavar="NAME",
                        help="coarticulation model to fit (default: %(default)s)")
    add_renamed(parser, "--model", "--coarticulation", "the coarticulation model to fit")
    parser.add_argument("--params", metavar="FILE",
                        help="start from this parameter file (default: the model's defaults)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting of the model to start from (as for 'festvis curves'); "
                             "repeatable")
    parser.add_argument("--fit", action="append", default=[], metavar="PATTERN",
                        help="parameters to fit: glob patterns over the vector names, e.g. "
                             "'bilabial.a.*' (repeatable or comma-separated; default: all)")
    parser.add_argument("--tie", action="store_true",
                        help="fit one common factor per --fit pattern (per class and "
                             "coefficient without --fit) instead of every entry alone")
    parser.add_argument("--list", action="store_true",
                        help="list the model's fittable parameters with values and bounds, "
                             "and exit")
    parser.add_argument("--fit-to", choices=("auto", "parameters", "measures"), default="auto",
                        help="compare parameters or measures (mm) with the references "
                             "(default auto: the parameters if the references have them)")
    parser.add_argument("--holdout", type=_fraction, default=0.25, metavar="FRACTION",
                        help="share of the utterances held out for testing (default: 0.25)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the held-out split (default: 0)")
    parser.add_argument("--max-evals", type=int, default=None, metavar="N",
                        help="limit on model evaluations (default: 100 per fitted variable)")
    parser.add_argument("--fps", type=float, default=None, metavar="N",
                        help="frame rate the references were made at, for the key-frame "
                             "placement (default: from each reference's time step)")
    parser.add_argument("--map", default="default", metavar="M",
                        help="viseme map (default: default)")
    add_head_argument(parser, old_spelling=False)
    parser.add_argument("--format", default=None, metavar="FORMAT",
                        help="format of the segmentation files: " + ", ".join(FORMAT_CHOICES)
                        + " (default: decided from the content)")
    parser.add_argument("--tier", default=None, metavar="NAME", help="TextGrid phone tier")
    parser.add_argument("--phoneset", default=None, metavar="NAME",
                        help="phone set of the labels (default: detected)")
    parser.add_argument("--unknown", choices=("error", "warn"), default="error",
                        help="unknown phones: stop (default) or map by features")
    parser.add_argument("-o", "--output", metavar="PARAMS.toml",
                        help="parameter file to write (required unless --list)")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import UsageError
    from ..fit import fit_references, format_report, initial_model, list_parameters
    from ..options import ReadOptions

    model = initial_model(args.coarticulation, args.params, args.param)
    if args.list:
        sys.stdout.write(list_parameters(model))
        return 0
    if not args.output:
        raise UsageError("festvis fit needs -o PARAMS.toml (the fitted parameter file)")
    if Path(args.output).suffix.lower() != ".toml":
        raise UsageError(f"{args.output}: the fitted parameters are written as a .toml file "
                         "(festvis compare and curves recognize parameter files by it)")
    patterns = [p.strip() for item in args.fit for p in item.split(",") if p.strip()]
    outcome = fit_references(args.references, model, patterns=patterns, tie=args.tie,
                             fit_to=args.fit_to, holdout=args.holdout, seed=args.seed,
                             max_evals=args.max_evals, fps=args.fps, viseme_map=args.map,
                             head_path=args.head, read_options=ReadOptions.from_args(args),
                             quiet=args.quiet)
    outcome.write(args.output)
    if not args.quiet:
        sys.stdout.write(format_report(outcome))
        print(f"festvis: wrote {args.output}", file=sys.stderr)
    return 0
