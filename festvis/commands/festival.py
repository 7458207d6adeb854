"""``festvis festival "TEXT" -o out.mp4``: Festival speaks, festvis shows the face.

Runs Festival as a subprocess with the festvis plugin (``festvis.scm``), takes
the segments and the wave of every utterance it synthesizes, joins them on one
time axis and renders the head with that audio, through the same functions as
``festvis render``. ``--keep DIR`` keeps Festival's files (numbered per
utterance, plus the joined ``festival.segs`` and ``festival.wav``) for reuse:
``festvis render DIR/festival.segs --audio DIR/festival.wav -o other.mp4``.
``--from-dir DIR`` skips Festival and joins what the plugin wrote into DIR in
your latest own Festival session (``festival --tts``, ``-b`` scripts): the
plugin's run file ``DIR/utt.run`` names that session's utterances, so files that
earlier sessions left in DIR are not joined. Like ``say``, the command reports
the voice and the phone set it read the labels in.
"""

from __future__ import annotations

import argparse

from ._common import add_curve_arguments
from ._render import add_look_arguments, add_video_arguments

NAME = ("festival",)
HELP = "synthesize text with Festival and render the talking head with its audio"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("text", nargs="?", metavar="TEXT",
                        help="the text to speak (or use --text-file)")
    parser.add_argument("--text-file", metavar="FILE",
                        help="read the text from FILE (UTF-8, or Latin-1 if it is not UTF-8; "
                        "'-' = standard input)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="video to write (.mp4, .gif, or a directory for PNG frames)")
    parser.add_argument("--voice", metavar="NAME",
                        help="Festival voice, e.g. kal_diphone or german_de2_os "
                        "(default: Festival's default voice)")
    parser.add_argument("--festival", metavar="PROGRAM", default=None,
                        help="the Festival executable (default: festival on PATH)")
    parser.add_argument("--from-dir", metavar="DIR",
                        help="do not run Festival: render the numbered files festvis.scm "
                        "wrote into DIR in its latest session (uttNNNN.segs/.wav from "
                        "festival --tts, a -b script ...; DIR/utt.run names them) as one "
                        "video")
    parser.add_argument("--keep", metavar="DIR",
                        help="keep Festival's segment and wave files in DIR")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing festival.wav / festival.segs in the --keep "
                        "DIR (default: refuse)")
    parser.add_argument("--phoneset", metavar="NAME", default=None,
                        help="phone set of the voice's labels, a file in lexicon/ (default: "
                        "the voice's Festival phone set where festvis has it, else detected)")
    parser.add_argument("--unknown", choices=("error", "warn"), default="error",
                        help="unknown phone: stop with an error (default) or map it by its "
                        "features and list it")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="seconds to allow Festival (default: no limit)")
    add_curve_arguments(parser)
    add_look_arguments(parser)
    add_video_arguments(parser)


def read_text(args: argparse.Namespace) -> str:
    """The text from the TEXT argument or ``--text-file`` (exactly one of them)."""
    from ..errors import InputError, UsageError
    from ..fileio import read_input_bytes

    if (args.text is None) == (args.text_file is None):
        raise UsageError("give the text either as TEXT or with --text-file, not "
                         + ("both" if args.text is not None else "neither"))
    if args.text is not None:
        return args.text
    data = read_input_bytes(args.text_file, "text")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        if b"\x00" in data:
            raise InputError("not a text file (it has NUL bytes)", file=args.text_file) from None
        return data.decode("latin-1")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..coarticulation import parse_params
    from ..errors import UsageError
    from ..fileio import check_companion, private_temporary_directory
    from ..frames import check_fps
    from ..model import load_model
    from ..phonesets import canonicalize, load_phoneset
    from ..render.video import output_kind
    from ..resources import available
    from ..tts.festival import (
        check_timeout,
        collect,
        festival_program,
        latest_run,
        run_festival,
        write_segs,
    )
    from ._render import curves_from_args, look_from_args, render_and_report

    # Everything that can be checked is checked before Festival runs.
    if args.from_dir is not None:
        if args.text is not None or args.text_file is not None:
            raise UsageError("--from-dir renders files already written: give no text")
        text = None
    else:
        text = read_text(args)
    output_kind(args.output)
    look_from_args(args)
    check_fps(args.fps, "--fps")
    parse_params(args.param)
    check_timeout(args.timeout)
    if text is not None:
        festival_program(args.festival)
    if args.phoneset is not None:
        load_phoneset(args.phoneset)
    model = load_model(args.head)
    if args.keep:
        for name in ("festival.wav", "festival.segs"):
            check_companion(Path(args.keep) / name, args.output, args.force)
    with private_temporary_directory("festival") as tmp:
        work = Path(args.keep) if args.keep else Path(tmp)
        try:
            work.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"--keep {args.keep}: cannot make the directory "
                             f"({exc.strerror})") from None
        if text is None:
            run = latest_run(args.from_dir)
            joined, notes = collect(run.parts, work / "festival.wav")
            joined.notes.extend(notes)
            festival_phoneset, voice = run.phoneset, run.voice or "unknown"
            if run.from_run_file and run.left_out:
                joined.notes.append(f"{args.from_dir}: the latest Festival run's "
                                    f"{len(run.parts)} utterance(s) ({run.parts[0].name}"
                                    f"..{run.parts[-1].name}); {run.left_out} from earlier "
                                    f"runs left out")
            elif not run.from_run_file:
                joined.notes.append(f"{args.from_dir}: no utt.run (festvis.scm before "
                                    f"version 2, or files made by hand): all "
                                    f"{len(run.parts)} numbered utterance(s) joined")
        else:
            result = run_festival(text, work, voice=args.voice, program=args.festival,
                                  timeout=args.timeout)
            joined, festival_phoneset = result.utterance, result.phoneset
            voice = result.voice
        if args.keep:
            write_segs(joined, work / "festival.segs")
        phoneset = args.phoneset
        if phoneset is None and festival_phoneset in available("lexicon"):
            phoneset = festival_phoneset
        utt = canonicalize(joined, phoneset, unknown=args.unknown)
        utt.notes.insert(0, voice_note(voice, festival_phoneset, utt, joined.audio))
        curves = curves_from_args(utt, model, args)
        source = ("the parts' recordings, joined" if text is None
                  else f"Festival's speech (voice {voice})")
        return render_and_report(curves, model, args.output, args, audio=joined.audio,
                                 audio_source=source, notes=list(utt.notes))


def voice_note(voice: str, festival_phoneset: str | None, utt, wave) -> str:
    """``Festival voice 'kal_diphone' (Festival phone set radio, read as radio): ...``.

    The counterpart of ``say``'s ``espeak-ng voice 'de': ...`` note, naming the
    phone set festvis read the labels in (``utt.phoneset``).
    """
    from ..tts.festival import wave_seconds

    fest = f"Festival phone set {festival_phoneset}, " if festival_phoneset else ""
    seconds = wave_seconds(wave) if wave is not None else utt.end
    return (f"Festival voice {voice!r} ({fest}labels read as phone set {utt.phoneset}): "
            f"{len(utt.segments)} segments, {seconds:.3f} s of speech")
