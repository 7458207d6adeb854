"""``festvis individualize``: a person's talking head from a frontal and a profile photo.

Reads the landmark file (``festvis annotate`` writes it), deforms the base model's
frontal and profile projections by Dirichlet free-form deformation so that its
reference points land on the person's, merges them to 3D, carries every viseme of
the base corpus along, runs guided PCA on the new corpus and writes the new model
(with the photo as texture). Render it with ``festvis render --model PERSON_MODEL``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = ("individualize",)
HELP = "make a person's head model from a frontal and a profile photo and their landmarks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Photos, landmarks, base model, side, texture, DFFD options, output."""
    parser.add_argument("--front", required=True, metavar="FRONT",
                        help="the frontal photo (PNG or JPEG)")
    parser.add_argument("--profile", required=True, metavar="PROFILE",
                        help="the profile photo (PNG or JPEG)")
    parser.add_argument("--landmarks", required=True, metavar="LANDMARKS.json",
                        help="the reference points marked in both photos (festvis annotate)")
    parser.add_argument("--side", choices=("left", "right"), default=None,
                        help="which side of the speaker the profile photo shows (default: as "
                             "the landmark file says)")
    parser.add_argument("--model", metavar="BASE", default=None,
                        help="the base model (default: the bundled generic head)")
    parser.add_argument("--texture", choices=("frontal", "cylindrical"), default="frontal",
                        help="frontal: the frontal photo projected on the head (the paper's); "
                             "cylindrical: a cylindrical texture blended from both photos")
    parser.add_argument("--texture-size", default="1024x1024", metavar="WxH",
                        help="size of a cylindrical texture in pixels (default: %(default)s)")
    parser.add_argument("--method", choices=("incremental", "direct"), default="incremental",
                        help="DFFD: insert the points one by one (the paper's, default) or take "
                             "every displacement from the reference points only")
    parser.add_argument("--order", choices=("index", "nearest", "farthest"), default="index",
                        help="insertion order of incremental DFFD (default: model point order)")
    parser.add_argument("--transfer", choices=("field", "displacement"), default="field",
                        help="how the visemes follow: through the deformation field (default) "
                             "or by adding each point's neutral displacement")
    parser.add_argument("-o", "--output", required=True, metavar="PERSON_MODEL",
                        help="the model file to write (.npz)")


def run(args: argparse.Namespace) -> int:
    """Individualize and write the model."""
    import dataclasses

    from ..errors import UsageError
    from ..individualize.build import Options, individualize
    from ..individualize.landmarks import read_landmarks
    from ..individualize.photos import read_photo
    from ..model import load_model, save_model
    from ..model.modelfile import check_model_path

    check_model_path(args.output)
    landmarks = read_landmarks(args.landmarks)
    if args.side is not None and args.side != landmarks.side:
        if landmarks.profile.points:
            raise UsageError(f"--side {args.side} contradicts {args.landmarks}, which was "
                             f"marked on a {landmarks.side} profile")
        landmarks = dataclasses.replace(landmarks, side=args.side)
    front = read_photo(args.front)
    profile = read_photo(args.profile)
    model = load_model(args.model)
    w, sep, h = args.texture_size.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit() and 16 <= int(w) <= 8192
            and 16 <= int(h) <= 8192):
        raise UsageError(f"--texture-size {args.texture_size!r}: expected WIDTHxHEIGHT, "
                         "16..8192 pixels each, e.g. 1024x1024")
    options = Options(texture=args.texture, method=args.method, order=args.order,
                      transfer=args.transfer, texture_size=(int(w), int(h)))
    result = individualize(model, landmarks, front, profile, options)
    out = save_model(result.model, Path(args.output))
    if not args.quiet:
        r = result.report
        fit = ", ".join(f"{v} {e:.2f} mm" for v, e in r["reference_fit_rms_mm"].items())
        scale = ", ".join(f"{v} {s * 10:.3f} mm/px ({r['scale_source'][v]})"
                          for v, s in r["scale_cm_per_px"].items())
        print(f"festvis individualize: wrote {out}\n  scale: {scale}\n"
              f"  reference points reproduced to {fit} RMS\n"
              f"  guided PCA on the new corpus: {r['pca_rms_error_mm_mean']:.3f} mm RMS "
              f"(max {r['pca_rms_error_mm_max']:.3f} mm)", file=sys.stderr)
    return 0
