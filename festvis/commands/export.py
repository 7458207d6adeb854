"""``festvis export``: an utterance's talking head as an animated glTF (``.glb``/``.gltf``).

The head with one morph target per articulatory channel, one animation of the weights
per coarticulation model (a key per video frame), the texture, and the sound beside it
(same stem) with the timing in the file's ``extras``. See :mod:`festvis.export.animated`.
"""

from __future__ import annotations

import argparse
import sys

from ._common import (
    add_curve_arguments,
    add_input_arguments,
    add_renamed,
    add_sound_arguments,
    fps_type,
    load_input,
    load_mbrola_input,
    viseme_map_from_args,
)

NAME = ("export",)
HELP = "export an utterance's animated head as glTF (.glb, .gltf) with its audio beside it"


def add_models_argument(parser: argparse.ArgumentParser) -> None:
    """``--coarticulation A,B`` takes several models (one animation each); ``--models`` was
    the old spelling of that and is an error naming it."""
    add_renamed(parser, "--models", "--coarticulation", "one coarticulation model, or several "
                "comma-separated")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input, curve, sound and output options."""
    add_input_arguments(parser)
    parser.add_argument("-o", "--output", required=True, metavar="FILE",
                        help="output: .glb (one file) or .gltf (with a .bin beside it)")
    add_curve_arguments(parser)
    add_models_argument(parser)
    parser.add_argument("--fps", type=fps_type, default=25.0, metavar="N",
                        help="video frames per second (default: %(default)s)")
    parser.add_argument("--max-error", type=float, default=None, metavar="MM",
                        help="key only the frames needed for every video frame to stay within "
                             "MM millimetres of festvis's head (default: key every frame)")
    add_sound_arguments(parser, "the recording to put beside the output")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing sound or .bin beside the output "
                             "(default: refuse)")


def model_names(args: argparse.Namespace) -> list[str]:
    """The coarticulation models asked for: ``--coarticulation A,B`` split at commas."""
    from ..errors import UsageError

    text = args.coarticulation
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise UsageError(f"--coarticulation {text!r}: expected names separated by commas")
    if len(set(names)) != len(names):
        raise UsageError(f"--coarticulation {text!r}: a model is named twice")
    return names


def input_and_sound(args: argparse.Namespace, workdir) -> tuple[object, object, str]:
    """Read the input; return it, the sound file to use and where that comes from.

    Without sound, the file is ``None`` and the text says why. With ``--mbrola`` a ``.pho``
    on standard input is saved into ``workdir`` for MBROLA first
    (:func:`festvis.tts.mbrola.pho_file`), as ``festvis render - --mbrola`` does.
    """
    from pathlib import Path

    from ..errors import UsageError

    if args.mbrola_ignore_missing and args.mbrola is None:
        raise UsageError("--mbrola-ignore-missing needs --mbrola VOICE")
    if args.mbrola is not None:
        from ..tts import mbrola

        with mbrola.pho_file(args.input, workdir) as pho:
            utt = load_mbrola_input(args, pho)
            beside = ("" if utt.audio is None
                      else f"; {Path(utt.audio).name} beside the input not used")
            wav = mbrola.synthesize(pho, args.mbrola, Path(workdir) / "speech.wav",
                                    ignore_missing_diphones=args.mbrola_ignore_missing)
        speaking = "standard input" if args.input == "-" else args.input
        return utt, wav, f"MBROLA voice {args.mbrola} speaking {speaking}{beside}"
    utt = load_input(args)
    beside = "" if utt.audio is None else f"; {Path(utt.audio).name} beside the input not used"
    if args.silent:
        return utt, None, f"--silent{beside}"
    if args.audio is not None:
        return utt, args.audio, f"{args.audio} (--audio{beside})"
    if utt.audio is not None:
        return utt, utt.audio, f"{Path(utt.audio).name} (found beside the input)"
    why = "no --audio WAV given and none beside the input"
    if utt.format == "pho":
        why += "; --mbrola VOICE (de1, de2 ...) would speak this .pho"
    return utt, None, why


def curves_for(utt, model, args: argparse.Namespace, names: list[str]) -> list:
    """The curves of ``utt`` under each coarticulation model in ``names``."""
    from ..coarticulation import parse_params
    from ..curves import compute_curves
    from ..frames import check_fps

    fps = check_fps(args.fps, "--fps")
    vmap = viseme_map_from_args(args)
    params = parse_params(args.param)
    if len(names) > 1 and params:
        from ..errors import UsageError

        raise UsageError("--param sets one model's settings; it cannot go with several --models")
    return [compute_curves(utt, model, viseme_map=vmap, coarticulation=name, fps=fps,
                           params=params) for name in names]


def run(args: argparse.Namespace) -> int:
    """Compute the curves and write the glTF with its sound."""
    from ..export.animated import check_output, write_animated_head
    from ..fileio import private_temporary_directory
    from ..model import load_model

    check_output(args.output)
    names = model_names(args)
    model = load_model(args.head)
    with private_temporary_directory("export") as tmp:
        utt, audio, source = input_and_sound(args, tmp)
        curves = curves_for(utt, model, args, names)
        result = write_animated_head(args.output, model, curves, audio=audio,
                                     audio_source=source, force=args.force,
                                     max_error_mm=args.max_error)
    if not args.quiet:
        sound = (f"audio: {source} -> {result.companions[0].name}" if audio is not None
                 else f"audio: none ({source})")
        for note in [*utt.notes, sound]:
            print(f"festvis: note: {note}", file=sys.stderr)
        keyed = ("" if args.max_error is None else
                 f" ({'/'.join(map(str, result.keys))} keys within {args.max_error:g} mm)")
        print(f"festvis: {result.n_frames} frames at {curves[0].fps:g} fps{keyed}, "
              f"{len(model.PARAMS)} morph targets, animations {', '.join(result.animations)} "
              f"-> {args.output}", file=sys.stderr)
    return 0
