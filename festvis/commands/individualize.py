"""``festvis individualize``: a person's talking head from a frontal and a profile photo.

With ``--auto`` the reference points are found by a face-landmark model (the extra
``festvis[auto]``), from the frontal photo alone or with a profile photo on a plain
background; see :mod:`festvis.individualize.auto`.

Otherwise it reads the landmark file (``festvis annotate`` writes it), deforms the base model's
frontal and profile projections by Dirichlet free-form deformation so that its
reference points land on the person's, merges them to 3D, carries every viseme of
the base corpus along, runs guided PCA on the new corpus and writes the new model
(with the photo as texture). Render it with ``festvis render --head PERSON_MODEL``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import add_head_argument

NAME = ("individualize",)
HELP = "make a person's head model from a frontal and a profile photo and their landmarks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Photos, landmarks, base model, side, texture, DFFD options, output."""
    parser.add_argument("photos", nargs="*", metavar="FRONT [PROFILE]",
                        help="the frontal photo and (optionally with --auto) the profile photo; "
                             "the same as --front and --profile")
    parser.add_argument("--front", metavar="FRONT", default=None,
                        help="the frontal photo (PNG or JPEG)")
    parser.add_argument("--profile", metavar="PROFILE", default=None,
                        help="the profile photo (PNG or JPEG)")
    parser.add_argument("--landmarks", metavar="LANDMARKS.json", default=None,
                        help="the reference points marked in both photos (festvis annotate); "
                             "with --auto: write the points found there, to correct them")
    parser.add_argument("--auto", action="store_true",
                        help="find the reference points automatically (a face-landmark model; "
                             "needs the extra festvis[auto]); without a profile photo the "
                             "depth comes from the base head, scaled to the person")
    parser.add_argument("--no-neutralize", action="store_true",
                        help="with --auto: keep a smile or an open mouth in the head's rest "
                             "shape instead of taking it off")
    parser.add_argument("--side", choices=("left", "right"), default=None,
                        help="which side of the speaker the profile photo shows (default: as "
                             "the landmark file says)")
    add_head_argument(parser, "the base head model (default: the bundled generic head)")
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
    from ..individualize.build import individualize
    from ..individualize.landmarks import read_landmarks
    from ..individualize.photos import read_photo
    from ..model import load_model, save_model
    from ..model.modelfile import check_model_path

    check_model_path(args.output)
    front_path, profile_path = _photo_paths(args)
    if args.auto:
        return _run_auto(args, front_path, profile_path)
    if profile_path is None or args.landmarks is None:
        raise UsageError("give FRONT PROFILE and --landmarks LANDMARKS.json (festvis annotate "
                         "writes it), or --auto to find the points automatically")
    landmarks = read_landmarks(args.landmarks)
    if args.side is not None and args.side != landmarks.side:
        if landmarks.profile.points:
            raise UsageError(f"--side {args.side} contradicts {args.landmarks}, which was "
                             f"marked on a {landmarks.side} profile")
        landmarks = dataclasses.replace(landmarks, side=args.side)
    front = read_photo(front_path)
    profile = read_photo(profile_path)
    model = load_model(args.head)
    result = individualize(model, landmarks, front, profile, _options(args))
    out = save_model(result.model, Path(args.output))
    _print_report(args, out, result.report)
    return 0


def _photo_paths(args: argparse.Namespace) -> tuple[str, str | None]:
    from ..errors import UsageError

    if len(args.photos) > 2:
        raise UsageError(f"at most two photos (FRONT PROFILE), got {len(args.photos)}")
    pos = [*list(args.photos), None, None]
    for name, flag, value in (("FRONT", "--front", pos[0]), ("PROFILE", "--profile", pos[1])):
        if value is not None and getattr(args, flag[2:]) is not None:
            raise UsageError(f"{name} given twice: as an argument and as {flag}")
    front = args.front or pos[0]
    if front is None:
        raise UsageError("no frontal photo: give FRONT (or --front)")
    return front, args.profile or pos[1]


def _options(args: argparse.Namespace):
    from ..errors import UsageError
    from ..individualize.build import Options

    w, sep, h = args.texture_size.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit() and 16 <= int(w) <= 8192
            and 16 <= int(h) <= 8192):
        raise UsageError(f"--texture-size {args.texture_size!r}: expected WIDTHxHEIGHT, "
                         "16..8192 pixels each, e.g. 1024x1024")
    return Options(texture=args.texture, method=args.method, order=args.order,
                   transfer=args.transfer, texture_size=(int(w), int(h)))


def _run_auto(args: argparse.Namespace, front_path: str, profile_path: str | None) -> int:
    """``--auto``: the reference points from the face-landmark model (festvis[auto])."""
    import dataclasses

    from ..errors import UsageError
    from ..individualize.auto import individualize_auto
    from ..individualize.facemesh import runtime_available
    from ..individualize.landmarks import write_landmarks
    from ..individualize.photos import read_photo
    from ..model import load_model, save_model

    runtime_available(raise_missing=True)
    if args.side == "left":
        raise UsageError("--auto reads right profiles only (the face looking to the right of "
                         "the image); mirror a left profile photo first")
    if args.landmarks is not None and Path(args.landmarks).suffix.lower() != ".json":
        raise UsageError(f"{args.landmarks}: the landmarks are written as a .json file")
    options = _options(args)
    front = read_photo(front_path)
    profile = read_photo(profile_path) if profile_path is not None else None
    model = load_model(args.head)
    result, found = individualize_auto(model, front, profile, options,
                                       neutralize=not args.no_neutralize,
                                       source=str(front_path),
                                       profile_source=None if profile_path is None
                                       else str(profile_path))
    if args.landmarks is not None:
        lm = found.landmarks
        if profile_path is not None:
            lm = dataclasses.replace(lm, profile=dataclasses.replace(
                lm.profile, image=Path(profile_path).name))
        write_landmarks(args.landmarks, dataclasses.replace(
            lm, front=dataclasses.replace(lm.front, image=Path(front_path).name)))
    out = save_model(result.model, Path(args.output))
    _print_report(args, out, result.report)
    if not args.quiet:
        for note in found.notes:
            print(f"  note: {note}", file=sys.stderr)
    return 0


def _print_report(args: argparse.Namespace, out, r) -> None:
    if not args.quiet:
        fit = ", ".join(f"{v} {e:.2f} mm" for v, e in r["reference_fit_rms_mm"].items())
        scale = ", ".join(f"{v} {s * 10:.3f} mm/px ({r['scale_source'][v]})"
                          for v, s in r["scale_cm_per_px"].items())
        print(f"festvis individualize: wrote {out}\n  scale: {scale}\n"
              f"  reference points reproduced to {fit} RMS\n"
              f"  guided PCA on the new corpus: {r['pca_rms_error_mm_mean']:.3f} mm RMS "
              f"(max {r['pca_rms_error_mm_max']:.3f} mm)", file=sys.stderr)
