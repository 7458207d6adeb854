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


class RenamedOption(argparse.Action):
    """An old spelling of an option: using it is a one-line error naming the new one.

    ``--model`` was the head model in most commands and the coarticulation model in
    ``fit``; now ``--head`` is always a head model file and ``--coarticulation`` always
    a coarticulation model.
    """

    def __init__(self, option_strings: list[str], dest: str, *, new: str, what: str,
                 **_: object) -> None:
        super().__init__(option_strings, dest=argparse.SUPPRESS, nargs="?",
                         default=argparse.SUPPRESS, help=argparse.SUPPRESS)
        self.new, self.what = new, what

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        parser.error(f"{option_string} is now {self.new} ({self.what})")


def add_sound_arguments(parser: argparse.ArgumentParser, audio_help: str) -> None:
    """Add ``--audio``, ``--mbrola``, ``--silent`` (where the sound comes from) and
    ``--mbrola-ignore-missing``; ``audio_help`` says what ``--audio``'s file is for."""
    sound = parser.add_mutually_exclusive_group()
    sound.add_argument("--audio", default=None, metavar="WAV",
                       help=f"{audio_help}; default: the input's own audio where the reader "
                            "found one")
    sound.add_argument("--mbrola", default=None, metavar="VOICE",
                       help="make the audio from the .pho input with MBROLA and this voice "
                            "(de1, de2, ... or a voice file)")
    sound.add_argument("--silent", action="store_true", help="write no audio")
    parser.add_argument("--mbrola-ignore-missing", action="store_true",
                        help="with --mbrola: let MBROLA skip diphones the voice lacks (mbrola -e), "
                             "as IMS German Festival does")


def load_mbrola_input(args: argparse.Namespace, pho) -> Utterance:
    """Read the ``.pho`` that ``--mbrola`` will speak (``pho``: the input, or standard
    input saved to a file by :func:`festvis.tts.mbrola.pho_file`).

    Raises
    ------
    UsageError
        If the input is not MBROLA ``.pho``.
    """
    from ..errors import UsageError

    utt = load_input(argparse.Namespace(**{**vars(args), "input": str(pho)}))
    if args.input == "-":
        utt.source = "-"
    if utt.format != "pho":
        raise UsageError(f"--mbrola synthesizes MBROLA .pho input; {args.input} was "
                         f"read as {utt.format}")
    return utt


def add_renamed(parser: argparse.ArgumentParser, old: str, new: str, what: str) -> None:
    """Make the old option spelling ``old`` an error that names ``new``."""
    parser.add_argument(old, action=RenamedOption, new=new, what=what)


def add_head_argument(parser: argparse.ArgumentParser, help_text: str | None = None, *,
                      old_spelling: bool = True) -> None:
    """Add ``--head MODEL.npz`` (a head model file); ``--model`` is an error naming it.

    ``old_spelling=False`` where ``--model`` meant something else (``fit``: the
    coarticulation model).
    """
    parser.add_argument("--head", default=None, metavar="MODEL.npz",
                        help=help_text or "head model file (.npz from build-model or "
                        "individualize; default: the bundled generic head)")
    if old_spelling:
        add_renamed(parser, "--model", "--head", "a head model file")


def add_rounding_lead_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--rounding-lead MS`` (read by :func:`viseme_map_from_args`)."""
    parser.add_argument("--rounding-lead", default=None, metavar="MS",
                        help="how far ahead of a rounded vowel (u: y: o: ...) its lip rounding "
                             "may show, in ms from 0 to 1000, or 'off' for the coarticulation "
                             "model's own anticipation (default: the viseme map's "
                             "context.rounding_lead_ms, 50 ms in the shipped maps, after "
                             "Moosmüller's measurements of German)")


def viseme_map_from_args(args: argparse.Namespace):
    """The viseme map ``--map`` names, with ``--rounding-lead`` in place of its own lead.

    Raises
    ------
    UsageError
        ``--rounding-lead: ...`` for a value outside :data:`festvis.options.LIMITS`.
    """
    from ..options import CLI_NAMES, LimitError, check_limits, rounding_lead_problem
    from ..visemes import load_viseme_map

    lead = getattr(args, "rounding_lead", None)
    try:
        check_limits(rounding_lead_ms=lead)
    except LimitError as exc:
        raise exc.named(CLI_NAMES) from None
    vmap = load_viseme_map(args.map)
    return vmap if lead is None else vmap.with_rounding_lead(rounding_lead_problem(lead)[0])


def add_curve_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--coarticulation``, ``--param``, ``--map``, ``--rounding-lead`` and ``--head``.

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
    add_rounding_lead_argument(parser)
    add_head_argument(parser)
