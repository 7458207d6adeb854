"""``festvis player``: one self-contained HTML page that plays the talking head with its sound.

Play, pause, scrub by frame, front/profile/three-quarter, and several coarticulation models
side by side in sync (``--models spline,cohen-massaro``). No network access at all: three.js,
the head (as the glTF ``festvis export`` writes) and the sound are inside the page, which
opens from ``file://``. See :mod:`festvis.export.player`.
"""

from __future__ import annotations

import argparse
import sys

from ._common import add_curve_arguments, add_input_arguments, add_sound_arguments, fps_type
from .export import add_models_argument

NAME = ("player",)
HELP = "write an offline web page (.html) playing the animated head with its audio"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input, curve, sound and page options."""
    add_input_arguments(parser)
    parser.add_argument("-o", "--output", required=True, metavar="PAGE",
                        help="the page to write (.html)")
    add_curve_arguments(parser)
    add_models_argument(parser)
    parser.add_argument("--fps", type=fps_type, default=25.0, metavar="N",
                        help="key frames per second (default: %(default)s)")
    add_sound_arguments(parser, "the recording the page plays")
    parser.add_argument("--view", choices=("front", "profile", "three-quarter"),
                        default="front", help="the view shown first (default: %(default)s)")
    parser.add_argument("--size", default="640x480", metavar="WxH",
                        help="size of each model's panel in pixels (default: %(default)s)")
    parser.add_argument("--background", default="white", metavar="COLOR",
                        help="background colour: a name, #rrggbb or R,G,B (default: white)")


def run(args: argparse.Namespace) -> int:
    """Compute the curves and write the page."""
    from pathlib import Path

    from ..errors import UsageError
    from ..export.player import player_page
    from ..fileio import private_temporary_directory, write_text_atomic
    from ..model import load_model
    from ..render import parse_color
    from ._render import parse_size
    from .export import curves_for, input_and_sound, model_names

    if Path(args.output).suffix.lower() not in (".html", ".htm"):
        raise UsageError(f"{args.output}: the player is written as an .html page")
    size = parse_size(args.size)
    if size[0] > 2048 or size[1] > 2048:
        raise UsageError(f"--size {args.size}: a panel is at most 2048x2048")
    background = parse_color(args.background)
    names = model_names(args)
    model = load_model(args.head)
    with private_temporary_directory("player") as tmp:
        utt, audio, source = input_and_sound(args, tmp)
        curves = curves_for(utt, model, args, names)
        page = player_page(model, curves, audio=audio, audio_source=source, size=size,
                           view=args.view, background=background,
                           title=f"festvis: {Path(args.input).name}")
    write_text_atomic(args.output, page)
    if not args.quiet:
        sound = f"audio: {source}" if audio is not None else f"audio: none ({source})"
        for note in [*utt.notes, sound]:
            print(f"festvis: note: {note}", file=sys.stderr)
        print(f"festvis: {curves[0].n_frames} frames at {curves[0].fps:g} fps, models "
              f"{', '.join(names)} -> {args.output}", file=sys.stderr)
    return 0
