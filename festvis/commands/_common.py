"""What every command that takes a segmentation shares: its input and curve options.

``add_input_arguments(parser)`` adds ``INPUT`` (a file or ``-``), ``--format``,
``--tier``, ``--phoneset`` and ``--unknown``; ``load_input(args)`` reads the
input and maps it onto German SAMPA. ``add_curve_arguments(parser)`` adds the
coarticulation model, its settings, the viseme map and the head model. Importing
this module stays cheap.
"""

from __future__ import annotations

import argparse

from ..segments import Utterance

FORMAT_CHOICES = ("auto", "festival-segs", "est-utt", "pho", "textgrid", "htk")


def fps_type(text: str) -> float:
    """argparse ``type`` of every ``--fps``: :func:`festvis.frames.parse_fps` (``30000/1001``)."""
    from ..errors import UsageError
    from ..frames import parse_fps

    try:
        return parse_fps(text, check=False)
    except UsageError as exc:
        raise argparse.ArgumentTypeError(exc.message.removeprefix(f"--fps {text!r}: ")
                                         ) from None


def add_input_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input options: ``INPUT``, ``--format``, ``--tier``, ``--phoneset``, ``--unknown``."""
    parser.add_argument("input", metavar="INPUT",
                        help="phone segmentation: TextGrid, MBROLA .pho, Festival .utt or "
                             "label file, HTK .lab; '-' reads standard input")
    parser.add_argument("--format", default=None, metavar="FORMAT",
                        help="input format: " + ", ".join(FORMAT_CHOICES)
                        + " (default: decided from the content)")
    parser.add_argument("--tier", default=None, metavar="NAME|NUMBER",
                        help="TextGrid tier with the phones, by name or by number from 1 "
                             "(default: MAU, phones, phone, segments, ... by name; KAN is "
                             "split into its phones)")
    parser.add_argument("--phoneset", default=None, metavar="NAME",
                        help="phone set of the labels, a file in lexicon/ (default: "
                             "detected from the labels)")
    parser.add_argument("--unknown", choices=("error", "warn"), default="error",
                        help="unknown phone: stop with an error (default) or map it by its "
                             "features and list it")


def load_input(args: argparse.Namespace) -> Utterance:
    """Read ``args.input`` and map its phones onto German SAMPA.

    Returns
    -------
    Utterance
        Every segment has ``phone`` set; ``format``, ``phoneset`` and ``notes``
        say what was read and how.
    """
    from ..api import read
    from ..options import ReadOptions

    return read(args.input, options=ReadOptions.from_args(args))


def add_curve_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--coarticulation``, ``--param``, ``--map`` and ``--model``.

    The options every command that computes articulatory curves shares (``curves``,
    ``render``, ``say``, ``festival``).
    """
    parser.add_argument("--coarticulation", default="cohen-massaro", metavar="NAME",
                        help="coarticulation model: spline (the paper's), linear, pchip, "
                             "cohen-massaro, cosi, ohman, or one installed as a plugin "
                             "(default: %(default)s)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting of the coarticulation model (VALUE as JSON or text), "
                             "e.g. --param cutoff=9 or --param params=my_dominance.toml; "
                             "repeatable")
    parser.add_argument("--map", default="default", metavar="MAP",
                        help="viseme map: a name in viseme_maps/ (default, paper) or a .toml "
                             "file (default: %(default)s)")
    parser.add_argument("--model", default=None, metavar="MODEL",
                        help="articulatory model file (default: the bundled generic head)")
