"""``festvis annotate``: mark the reference points of two photos in a local web page.

Starts a web server on 127.0.0.1 (this computer only), opens the page in the
browser and serves until interrupted (Ctrl-C). The page asks for each reference
point in turn, with a picture of where it lies on the base model; points can be
dragged to correct them, the photo zoomed (wheel, + and -) and panned (drag the
background). "Save" writes the landmark file for ``festvis individualize``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import add_head_argument

NAME = ("annotate",)
HELP = "mark the reference points on a frontal and a profile photo in a local web page"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Photos, output file, profile side, base model, port."""
    parser.add_argument("front", metavar="FRONT", help="the frontal photo (PNG or JPEG)")
    parser.add_argument("profile", metavar="PROFILE", help="the profile photo (PNG or JPEG)")
    parser.add_argument("-o", "--output", required=True, metavar="LANDMARKS.json",
                        help="the landmark file to write (an existing one is loaded to be "
                             "corrected)")
    parser.add_argument("--side", choices=("left", "right"), default=None,
                        help="which side of the speaker the profile photo shows (default: "
                             "that of an existing LANDMARKS.json, else right)")
    add_head_argument(parser, "base head model whose reference points are shown (default: "
                      "the bundled generic head)")
    parser.add_argument("--port", type=int, default=0,
                        help="port to listen on (default: any free port)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on; only 127.0.0.1 (localhost) is accepted")
    parser.add_argument("--auto", action="store_true",
                        help="open with the points found automatically (festvis[auto]): the "
                             "frontal ones from the face-landmark model, the profile ones from "
                             "the silhouette on a plain background; ignored when LANDMARKS.json "
                             "exists")
    parser.add_argument("--no-browser", action="store_true",
                        help="do not open a browser; just print the page's address")


def run(args: argparse.Namespace) -> int:
    """Serve the page until interrupted."""
    from ..annotate import AnnotationServer, check_bind_address, make_saver, page_config
    from ..errors import UsageError
    from ..individualize.landmarks import read_landmarks
    from ..model import load_model

    check_bind_address(args.host)
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be 0..65535, got {args.port}")
    front, profile, output = Path(args.front), Path(args.profile), Path(args.output)
    if output.suffix.lower() != ".json":
        raise UsageError(f"{output}: the landmarks are written as a .json file")
    initial = read_landmarks(output) if output.exists() else None
    side = args.side or (initial.side if initial is not None else "right")
    if initial is not None and args.side and initial.side != args.side:
        raise UsageError(f"{output} was marked on a {initial.side} profile, but --side is "
                         f"{args.side}")
    model = load_model(args.head)
    if args.auto and initial is None:
        initial = _auto_initial(model, front, profile, side)
    config = page_config(model, side, initial)
    server = AnnotationServer(front, profile, output, config,
                              make_saver(output, front, profile, side),
                              host=args.host, port=args.port)
    print(f"festvis annotate: {server.url}  (Ctrl-C to stop)", file=sys.stderr, flush=True)
    if not args.no_browser:
        import webbrowser

        webbrowser.open(server.url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.shutdown()
    if server.save_count == 0:
        print(f"festvis annotate: nothing was saved to {output}", file=sys.stderr)
    return 0


def _auto_initial(model, front: Path, profile: Path, side: str):
    """The automatic points to start from; the profile's only where its outline is plain."""
    from ..errors import InputError, UsageError
    from ..individualize.auto import auto_landmarks
    from ..individualize.facemesh import runtime_available
    from ..individualize.landmarks import Landmarks, ViewLandmarks
    from ..individualize.photos import read_photo

    runtime_available(raise_missing=True)
    if side != "right":
        raise UsageError("--auto finds the profile points of a right profile only")
    front_img, profile_img = read_photo(front), read_photo(profile)
    found = auto_landmarks(model, front_img, None, neutralize=False, source=str(front))
    h, w = profile_img.shape[:2]
    prof = ViewLandmarks((w, h), {}, profile.name)
    try:
        prof = auto_landmarks(model, front_img, profile_img, neutralize=False,
                              source=str(front), profile_source=str(profile)).landmarks.profile
        print("festvis annotate: placed the frontal points (face-landmark model) and the "
              "profile points (silhouette); correct them and save", file=sys.stderr)
    except InputError as exc:
        print(f"festvis annotate: placed the frontal points; the profile points are yours to "
              f"place ({exc.message.split(':')[0]})", file=sys.stderr)
    return Landmarks(found.landmarks.front, prof, side, None, None)
