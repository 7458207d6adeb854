"""``festvis model show``: render the head at one viseme, or a contact sheet of all of them.

``--viseme V`` renders one corpus viseme (``a:``, ``aka``, ``_`` ...); ``--alpha
NAME=VALUE`` sets single parameters on top of it (to explore what jaw1 or lips2 do);
``--all`` lays out every corpus viseme of the model as a labelled grid, which is how a
person checks a head at a glance.
"""

from __future__ import annotations

import argparse

from ._render import add_look_arguments

NAME = ("model", "show")
HELP = "render the head at a viseme (PNG), or a labelled contact sheet of all its visemes"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the model, viseme and look options."""
    parser.add_argument("model", nargs="?", default=None, metavar="MODEL",
                        help="model file (default: the bundled generic head)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--viseme", nargs="+", default=None, metavar="V",
                       help="corpus viseme(s) to show (default: the rest position _); "
                            "several give a labelled sheet of just those")
    which.add_argument("--all", action="store_true",
                       help="a contact sheet of every corpus viseme, labelled (each tile frames "
                            "the mouth at 240x180 unless --frame or --size say otherwise)")
    parser.add_argument("--alpha", action="append", default=[], metavar="NAME=VALUE",
                        help="set an articulatory parameter (jaw1, lips1, lips2, lips3, jaw2, "
                             "lar1) to VALUE; repeatable")
    parser.add_argument("--columns", type=int, default=None, metavar="N",
                        help="contact sheet columns (default: about square)")
    parser.add_argument("-o", "--output", required=True, metavar="PNG",
                        help="image to write (.png or .jpg)")
    # the same look defaults as render (fxaa, the head framed) except the size of a still;
    # a sheet of several visemes frames the mouth unless --frame says otherwise
    add_look_arguments(parser, size="480x480")
    parser.set_defaults(frame=None)


#: Size of a single viseme's image (the --size default).
SINGLE_SIZE = "480x480"
#: A sheet compares mouths: each tile frames the mouth at this size unless --frame or
#: --size say otherwise (44 visemes of the bundled head: about 2400x2100 px, not 4800x5280
#: of whole heads).
SHEET_FRAME = "mouth"
SHEET_TILE = "240x180"


def parse_alpha(items: list[str], base) -> object:
    """Apply ``["jaw1=1.5", ...]`` to a copy of ``base`` (6,); UsageError for bad items."""
    import numpy as np

    from ..errors import UsageError
    from ..model import PARAMS

    alpha = np.array(base, dtype=float)
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in PARAMS:
            raise UsageError(f"--alpha {item!r}: expected NAME=VALUE with NAME one of "
                             + ", ".join(PARAMS))
        try:
            alpha[PARAMS.index(key)] = float(value)
        except ValueError:
            raise UsageError(f"--alpha {item!r}: {value!r} is not a number") from None
    return alpha


def contact_sheet(tiles, labels: list[str], columns: int | None = None,
                  background=(255, 255, 255)):
    """Arrange equally sized (H, W, 3) uint8 tiles in a grid, each labelled below.

    Returns an (H', W', 3) uint8 image.
    """
    import math

    import numpy as np
    from PIL import Image, ImageDraw, ImageFont

    n = len(tiles)
    columns = columns or max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / columns)
    th, tw = tiles[0].shape[:2]
    font_size = max(10, th // 12)
    try:
        font = ImageFont.load_default(size=font_size)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    label_h = font_size + 8
    ink = (0, 0, 0) if sum(background) > 382 else (255, 255, 255)
    sheet = Image.new("RGB", (columns * tw, rows * (th + label_h)), tuple(background))
    draw = ImageDraw.Draw(sheet)
    for i, (tile, label) in enumerate(zip(tiles, labels, strict=True)):
        r, c = divmod(i, columns)
        x, y = c * tw, r * (th + label_h)
        sheet.paste(Image.fromarray(np.asarray(tile)), (x, y))
        width = draw.textlength(label, font=font)
        draw.text((x + (tw - width) / 2, y + th + 3), label, fill=ink, font=font)
    return np.asarray(sheet)


def run(args: argparse.Namespace) -> int:
    """Render the viseme(s) and write the image."""
    import sys
    from pathlib import Path

    import imageio.v3 as iio
    import numpy as np

    from ..errors import UsageError
    from ..fileio import atomic_path
    from ..model import load_model
    from ..progress import progress
    from ..render import iter_frames
    from ._render import look_from_args

    suffix = Path(args.output).suffix.lower()
    if suffix not in (".png", ".jpg", ".jpeg"):
        raise UsageError(f"{args.output}: model show writes a .png or .jpg image")
    if args.columns is not None and args.columns < 1:
        raise UsageError("--columns must be at least 1")
    sheet = args.all or (args.viseme is not None and len(args.viseme) > 1)
    if args.frame is None:
        args.frame = SHEET_FRAME if sheet else "head"
    if sheet and args.size == SINGLE_SIZE:
        args.size = SHEET_TILE
    options = look_from_args(args)
    model = load_model(args.model)
    if sheet:
        labels = list(model.viseme_labels) if args.all else list(args.viseme)
        alphas = np.array([parse_alpha(args.alpha, model.alpha_of(lab)) for lab in labels])
        tiles = list(progress(iter_frames(model, alphas, options), total=len(labels),
                              desc="visemes", quiet=args.quiet, unit="viseme"))
        image = contact_sheet(tiles, labels, args.columns,
                              tuple(round(c * 255) for c in options.background))
        what = f"{len(labels)} visemes"
    else:
        label = args.viseme[0] if args.viseme is not None else "_"
        base = model.alpha_of(label) if (args.viseme is not None or model.has_viseme("_")) \
            else np.zeros(6)
        alpha = parse_alpha(args.alpha, base)
        image = next(iter_frames(model, alpha[None, :], options))
        what = f"viseme {label}" + (f" with {', '.join(args.alpha)}" if args.alpha else "")
    with atomic_path(args.output) as tmp:
        iio.imwrite(tmp, image)
    if not args.quiet:
        print(f"festvis: {what} ({options.view}, {image.shape[1]}x{image.shape[0]}) -> "
              f"{args.output}", file=sys.stderr)
    return 0
