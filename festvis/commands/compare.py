"""``festvis compare``: run several coarticulation models on one utterance and report.

Writes a report directory with plots (PNG, SVG), measure tables (CSV,
Markdown), an HTML page that works offline, and a side-by-side video; see
:mod:`festvis.compare.report` for the layout.
"""

from __future__ import annotations

import argparse
import sys

from ._common import (
    add_head_argument,
    add_input_arguments,
    add_renamed,
    add_rounding_lead_argument,
    fps_type,
    load_input,
    load_mbrola_input,
    viseme_map_from_args,
)

NAME = ("compare",)
HELP = "compare coarticulation models on one utterance: plots, measures, side-by-side video"

DEFAULT_MODELS = "spline,cohen-massaro"


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return v


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_input_arguments(parser)
    parser.add_argument("--coarticulation", default=DEFAULT_MODELS, metavar="LIST",
                        help="comma-separated coarticulation models; NAME@PARAMS.toml or "
                             "PARAMS.toml uses parameters written by 'festvis fit' "
                             f"(default: {DEFAULT_MODELS})")
    parser.add_argument("--reference", metavar="CSV",
                        help="reference trajectories (CSV with a time column and parameter "
                             "and/or measure columns, e.g. 'festvis curves' output or measured "
                             "data): RMSE and correlation per model")
    parser.add_argument("--map", default="default", metavar="M",
                        help="viseme map: a name in viseme_maps/ or a TOML file "
                             "(default: default)")
    add_rounding_lead_argument(parser)
    add_renamed(parser, "--models", "--coarticulation", "the comma-separated coarticulation "
                "models to compare")
    add_head_argument(parser)
    parser.add_argument("--fps", type=fps_type, default=25.0, metavar="N",
                        help="video frame rate (default: 25): of the side-by-side video, the "
                             "frame-to-frame steps and the closures seen on a video frame")
    parser.add_argument("--analysis-fps", type=fps_type, default=100.0, metavar="N",
                        help="frame rate of the curves the measures, tables and plots are "
                             "computed from (default: 100); values between frames are "
                             "interpolated linearly")
    parser.add_argument("--no-video", dest="video", action="store_false",
                        help="leave out the side-by-side video (the slow part)")
    parser.add_argument("--size", default="640x480", metavar="WxH",
                        help="size of each head in the video (default: 640x480, as render's "
                             "frame)")
    sound = parser.add_mutually_exclusive_group()
    sound.add_argument("--audio", metavar="WAV",
                       help="sound for the video and the plots' waveform (default: the input's "
                            "own recording, if any)")
    sound.add_argument("--mbrola", default=None, metavar="VOICE",
                       help="make the sound from the .pho input with MBROLA and this voice "
                            "(de1, de2, ... or a voice file), as render --mbrola does")
    parser.add_argument("--mbrola-ignore-missing", action="store_true",
                        help="with --mbrola: let MBROLA skip diphones the voice lacks (mbrola -e)")
    parser.add_argument("--view", choices=("front", "profile", "three-quarter"),
                        default="front", help="camera direction of the video (default: front)")
    parser.add_argument("--framing", choices=("head", "mouth"), default="head",
                        help="what the video's camera frames: the whole head (default) or "
                             "the mouth, close up")
    parser.add_argument("--backend", default="moderngl",
                        help="renderer backend: moderngl (default) or pyrender")
    parser.add_argument("--closure-mm", type=_positive, default=1.0, metavar="MM",
                        help="lip aperture at or below which the lips count as closed "
                             "(default: 1)")
    parser.add_argument("--contact-mm", type=_positive, default=1.0, metavar="MM",
                        help="lower-lip to upper-teeth distance counted as f/v contact "
                             "(default: 1)")
    parser.add_argument("--target-mm", type=_positive, default=1.0, metavar="MM",
                        help="distance from a vowel target counted as reaching it (default: 1)")
    parser.add_argument("--rest-mm", type=_positive, default=1.0, metavar="MM",
                        help="distance from the rest position counted as at rest (default: 1)")
    parser.add_argument("-o", "--output", required=True, metavar="REPORT_DIR",
                        help="report directory to write (created; an earlier report there is "
                             "replaced)")


def run(args: argparse.Namespace) -> int:
    import contextlib
    from pathlib import Path

    from ..compare.models import parse_models
    from ..compare.reference import read_reference
    from ..errors import UsageError
    from ..fileio import private_temporary_directory
    from ..frames import check_fps
    from ..model import load_model
    from ..options import parse_size, video_size_problem

    if args.mbrola_ignore_missing and args.mbrola is None:
        raise UsageError("--mbrola-ignore-missing needs --mbrola VOICE")
    fps = check_fps(args.fps, "--fps")
    analysis_fps = check_fps(args.analysis_fps, "--analysis-fps")
    cell = parse_size(args.size, "--size")
    if args.video and video_size_problem(cell):
        raise UsageError(f"--size: {video_size_problem(cell)}")
    specs = parse_models(args.coarticulation)
    with contextlib.ExitStack() as stack:
        # made first, so that an error ends the video's process before the folder goes
        tmp = stack.enter_context(private_temporary_directory("compare"))
        video = None
        if args.video:
            from ..compare.video import VideoProcess

            # the video's process starts now: it sets up its renderer while this one reads
            # the input and computes the curves (issue 16: the two cores)
            video = stack.enter_context(VideoProcess(
                args.head, len(specs), cell=cell, view=args.view, framing=args.framing,
                backend=args.backend))
        vmap = viseme_map_from_args(args)
        head = load_model(args.head)
        reference = read_reference(args.reference) if args.reference else None
        audio = args.audio
        if args.mbrola is not None:
            from ..tts import mbrola

            with mbrola.pho_file(args.input, tmp) as pho:
                utt = load_mbrola_input(args, pho)
                audio = mbrola.synthesize(pho, args.mbrola, Path(tmp) / "speech.wav",
                                          ignore_missing_diphones=args.mbrola_ignore_missing)
                utt.notes.append(f"audio: MBROLA voice {args.mbrola} speaking "
                                 f"{'standard input' if args.input == '-' else args.input}")
        else:
            utt = load_input(args)
        return _compare(args, utt, head, specs, reference, audio, vmap, fps=fps,
                        analysis_fps=analysis_fps, cell=cell, video=video, tmp=Path(tmp))


def _compare(args, utt, head, specs, reference, audio, vmap, *, fps: float,
             analysis_fps: float, cell: tuple[int, int], video=None, tmp=None) -> int:
    from ..compare.comparison import compare, model_curves
    from ..compare.metrics import Thresholds
    from ..compare.report import write_report

    thresholds = Thresholds(closure_mm=args.closure_mm, contact_mm=args.contact_mm,
                            target_mm=args.target_mm, rest_mm=args.rest_mm)
    video_curves = None
    if video is not None:
        # the video's curves first: the other process renders from them while this one
        # computes the measures' (at --analysis-fps), draws the plots, writes the report
        video_curves = model_curves(utt, head, specs, viseme_map=vmap, fps=fps)
        video.start(tmp / "compare.mp4", [s.label for s in specs],
                    [c.channels(head) for c in video_curves], utt.segments, fps=fps,
                    audio=audio if audio is not None else utt.audio, quiet=args.quiet)
    comp = compare(utt, head, specs, viseme_map=vmap, fps=fps, analysis_fps=analysis_fps,
                   reference=reference, thresholds=thresholds, video_curves=video_curves)
    out = write_report(comp, args.output, video=args.video, cell=cell, audio=audio,
                       backend=args.backend, view=args.view, framing=args.framing,
                       quiet=args.quiet, video_process=video)
    if not args.quiet:
        from ..compare.table import summary, summary_table, to_markdown

        results = [r.result for r in comp.runs]
        sys.stdout.write(to_markdown(summary_table(summary(results), comp.labels)))
        for note in comp.notes:
            print(f"festvis: note: {note}", file=sys.stderr)
        print(f"festvis: wrote {out}/index.html", file=sys.stderr)
    return 0
