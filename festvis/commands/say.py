"""``festvis say``: German text to a talking head with its voice, nothing else installed.

The built-in front end (espeak-ng from the ``espeakng-loader`` wheel) speaks the text
and reports each phone with its position in the audio; the phones go through the
``espeak_de`` phone set onto German SAMPA, then visemes, coarticulation and the
renderer; the speech becomes the soundtrack.
"""

from __future__ import annotations

import argparse

from ._common import add_curve_arguments
from ._render import add_look_arguments, add_video_arguments

NAME = ("say",)
HELP = "speak German text with the built-in voice (espeak-ng) and render the talking head"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the text, voice, curve, look and video options."""
    parser.add_argument("text", metavar="TEXT",
                        help="what to say (German); '-' reads the text from standard input")
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="output: a video file (.mp4, .mov, .mkv), a .gif, or a directory "
                             "(ending in /) for PNG frames")
    parser.add_argument("--voice", default="de", metavar="VOICE",
                        help="espeak-ng voice: de, or a variant such as de+f3, de+m2 "
                             "(default: %(default)s)")
    parser.add_argument("--rate", type=int, default=None, metavar="WPM",
                        help="speaking rate in words per minute (espeak-ng default 175)")
    parser.add_argument("--pitch", type=int, default=None, metavar="0-100",
                        help="base pitch (espeak-ng default 50)")
    parser.add_argument("--wav", default=None, metavar="FILE",
                        help="also keep the speech as a WAV file")
    parser.add_argument("--segments", default=None, metavar="FILE",
                        help="also write the timed phones as a Festival label file "
                             "(espeak-ng names: read it back with --phoneset espeak_de)")
    parser.add_argument("--unknown", choices=("error", "warn"), default="error",
                        help="a phone espeak-ng makes that festvis does not know: stop with "
                             "an error (default, as in every command) or map it by its "
                             "features and list it (warn)")
    add_curve_arguments(parser)
    add_look_arguments(parser)
    add_video_arguments(parser)


def _text(args: argparse.Namespace) -> str:
    import sys

    from ..errors import UsageError

    if args.text == "-":
        data = sys.stdin.buffer.read()
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError:
            raise UsageError("the text on standard input is not UTF-8") from None
    return args.text


def run(args: argparse.Namespace) -> int:
    """Speak, compute the curves, render and encode."""
    from pathlib import Path

    from ..fileio import atomic_path, private_temporary_directory
    from ..model import load_model
    from ..phonesets import canonicalize
    from ..render.video import output_kind
    from ..tts.espeak import synthesize
    from ._render import curves_from_args, look_from_args, render_and_report

    output_kind(args.output)
    look_from_args(args)
    text = _text(args)
    model = load_model(args.head)
    with private_temporary_directory("say") as tmp:
        utt, wav = synthesize(text, args.voice, wav_out=Path(tmp) / "speech.wav",
                              rate_wpm=args.rate, pitch=args.pitch)
        utt = canonicalize(utt, utt.phoneset, unknown=args.unknown)
        curves = curves_from_args(utt, model, args)
        status = render_and_report(curves, model, args.output, args, audio=wav,
                                   audio_source=f"espeak-ng speech (voice {args.voice})",
                                   notes=list(utt.notes))
        if args.wav is not None:
            with atomic_path(args.wav) as out:
                out.write_bytes(Path(wav).read_bytes())
        if args.segments is not None:
            _write_segments(utt, args.segments)
    return status


def _write_segments(utt, path: str) -> None:
    """Festival xlabel: ``#`` then ``end 121 name`` per segment (end times in s)."""
    from ..fileio import write_text_atomic

    lines = ["separator ;", "nfields 1", "#"]
    lines += [f"{seg.end:.6f} 121 {seg.label}" for seg in utt.segments]
    write_text_atomic(path, "\n".join(lines) + "\n")
