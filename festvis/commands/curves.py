"""``festvis curves``: articulatory curves of an utterance at the video frame rate.

Writes, for every frame, the six articulatory parameters and the geometric
measures in mm (lip aperture, width, protrusion, jaw opening, lower lip to
teeth) as CSV or JSON, and optionally the chosen visemes as a Praat TextGrid
(tiers phones, visemes, keyframes) to inspect in Praat beside the phones.
"""

from __future__ import annotations

import argparse
import sys

from ._common import (
    add_curve_arguments,
    add_input_arguments,
    fps_type,
    load_input,
    viseme_map_from_args,
)

NAME = ("curves",)
HELP = "compute articulatory curves (alpha and measures per frame) with a coarticulation model"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input options and the curve options."""
    add_input_arguments(parser)
    add_curve_arguments(parser)
    parser.add_argument("--fps", type=fps_type, default=25.0, metavar="N",
                        help="video frame rate in frames/s (default: %(default)s)")
    parser.add_argument("-o", "--output", default="-", metavar="FILE",
                        help="curves file, .csv or .json ('-': CSV on standard output, "
                             "the default)")
    parser.add_argument("--textgrid", default=None, metavar="FILE",
                        help="also write the chosen visemes as a TextGrid")
    parser.add_argument("--arkit", action="store_true",
                        help="write the 52 ARKit blendshape weights per frame instead (fitted "
                             "to the head's motion, 0..1, with the fitting error in mm)")


def run(args: argparse.Namespace) -> int:
    """Compute the curves and write them."""
    import contextlib
    from pathlib import Path

    from ..coarticulation import parse_params
    from ..curves import compute_curves, curves_csv, viseme_textgrid, write_curves
    from ..errors import UsageError
    from ..fileio import atomic_path
    from ..frames import check_fps
    from ..model import load_model

    if args.output != "-" and Path(args.output).suffix.lower() not in (".csv", ".json"):
        raise UsageError(f"{args.output}: curves are written as .csv or .json")
    if args.textgrid is not None and Path(args.textgrid).suffix.lower() != ".textgrid":
        raise UsageError(f"{args.textgrid}: the viseme tiers are written as a .TextGrid")
    check_fps(args.fps, "--fps")
    params = parse_params(args.param)
    vmap = viseme_map_from_args(args)
    model = load_model(args.head)
    utt = load_input(args)
    curves = compute_curves(utt, model, viseme_map=vmap, coarticulation=args.coarticulation,
                            fps=args.fps, params=params)
    arkit = None
    if args.arkit:
        from ..export.arkit import arkit_csv, arkit_json, fit_arkit

        fitted = fit_arkit(model, curves.alpha, curves.times, tongue=curves.tongue)
        arkit = (arkit_json(fitted, curves.fps) if args.output.lower().endswith(".json")
                 else arkit_csv(fitted))
    with contextlib.ExitStack() as stack:
        # Both files go to temporary names first; the TextGrid is renamed into place
        # before the curves, and a failure in either leaves neither file.
        out = None if args.output == "-" else stack.enter_context(atomic_path(args.output))
        if args.textgrid:
            tmp = stack.enter_context(atomic_path(args.textgrid))
            viseme_textgrid(curves).save(str(tmp), format="long_textgrid",
                                         includeBlankSpaces=True)
        if arkit is not None:
            if out is None:
                sys.stdout.write(arkit)
            else:
                out.write_text(arkit, encoding="utf-8")
        elif out is None:
            sys.stdout.write(curves_csv(curves))
        else:
            write_curves(curves, out)
    if not args.quiet:
        beside = ("" if utt.audio is None
                  else f"; {Path(utt.audio).name} beside the input not read")
        for note in [*utt.notes, f"audio: none (curves come from the segment times{beside})"]:
            print(f"festvis: note: {note}", file=sys.stderr)
        if args.output != "-":
            what = " as ARKit weights" if args.arkit else ""
            print(f"festvis: {curves.n_frames} frames ({curves.coarticulation}, map "
                  f"{curves.viseme_map}, {curves.fps:g} fps){what} -> {args.output}",
                  file=sys.stderr)
        if args.arkit:
            print(f"festvis: note: ARKit fit: RMS error {fitted.rms_mm.mean():.2f} mm on "
                  f"average, at most {fitted.rms_mm.max():.2f} mm (largest point "
                  f"{fitted.max_mm.max():.1f} mm); shapes from {fitted.source}",
                  file=sys.stderr)
    return 0
