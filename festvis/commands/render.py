"""``festvis render``: a phone segmentation (plus its recording) to a talking-head video.

Takes every input format the readers know (TextGrid, MBROLA .pho, Festival files,
HTK labels, standard input); the soundtrack is ``--audio``, or speech made from a
``.pho`` by MBROLA (``--mbrola VOICE``), or none. The output kind follows ``-o``:
``.mp4`` (H.264 + AAC), ``.gif``, or a directory of PNG frames.
"""

from __future__ import annotations

import argparse

from ._common import (
    add_curve_arguments,
    add_input_arguments,
    add_sound_arguments,
    load_input,
    load_mbrola_input,
)
from ._render import add_look_arguments, add_video_arguments

NAME = ("render",)
HELP = "render a segmentation (TextGrid, .pho, Festival, HTK) to video with its audio"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input, curve, look and video options."""
    add_input_arguments(parser)
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="output: a video file (.mp4, .mov, .mkv), a .gif, or a directory "
                             "(ending in /) for PNG frames")
    add_sound_arguments(parser, "the recording to mux in (WAV, or anything ffmpeg reads)")
    add_curve_arguments(parser)
    add_look_arguments(parser)
    add_video_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Read the input, compute the curves, render and encode."""
    from pathlib import Path

    from ..errors import UsageError
    from ..fileio import private_temporary_directory
    from ..model import load_model
    from ..render.video import output_kind
    from ._render import curves_from_args, look_from_args, render_and_report

    output_kind(args.output)  # a wrong output name fails before any work
    look_from_args(args)
    if args.mbrola_ignore_missing and args.mbrola is None:
        raise UsageError("--mbrola-ignore-missing needs --mbrola VOICE")
    model = load_model(args.head)
    if args.mbrola is not None:
        from ..tts import mbrola

        # MBROLA runs before the curves so that a missing voice or diphone fails fast; a
        # .pho on standard input is saved to a file for it (MBROLA opens its input by name)
        with private_temporary_directory("mbrola") as tmp, \
                mbrola.pho_file(args.input, tmp) as pho:
            utt = load_mbrola_input(args, pho)
            beside = ("" if utt.audio is None
                      else f"; {Path(utt.audio).name} beside the input not used")
            speaking = "standard input" if args.input == "-" else args.input
            wav = mbrola.synthesize(pho, args.mbrola, Path(tmp) / "speech.wav",
                                    ignore_missing_diphones=args.mbrola_ignore_missing)
            curves = curves_from_args(utt, model, args)
            return render_and_report(
                curves, model, args.output, args, audio=wav, notes=list(utt.notes),
                audio_source=f"MBROLA voice {args.mbrola} speaking {speaking}{beside}")
    utt = load_input(args)
    notes = list(utt.notes)
    beside = "" if utt.audio is None else f"; {Path(utt.audio).name} beside the input not used"
    curves = curves_from_args(utt, model, args)
    if args.silent:
        return render_and_report(curves, model, args.output, args, audio=None, notes=notes,
                                 audio_source=f"--silent{beside}")
    if args.audio is not None:
        audio, source = args.audio, f"{args.audio} (--audio{beside})"
    elif utt.audio is not None:
        audio, source = utt.audio, f"{Path(utt.audio).name} (found beside the input)"
    else:
        audio, source = None, no_audio_reason(utt)
        if output_kind(args.output) == "video":
            source += ": the video is silent"
    return render_and_report(curves, model, args.output, args, audio=audio, notes=notes,
                             audio_source=source)


def no_audio_reason(utt) -> str:
    """Why a render has no sound, and how to give it one (a .pho can be spoken by MBROLA)."""
    if utt.format == "pho":
        return ("no --audio WAV given and none beside the input; --mbrola VOICE (de1, de2 ...) "
                "would speak this .pho")
    return "no --audio WAV given and none beside the input"
