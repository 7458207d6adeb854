"""Options shared by the commands that render video (``render``, ``say``) or stills.

``add_look_arguments`` adds what a frame looks like (view, size, background, backend,
multisampling); ``add_video_arguments`` the frame rate and encoder settings (the
coarticulation model, viseme map and head model come from
:func:`festvis.commands._common.add_curve_arguments`). The ``*_from_args`` functions
turn parsed options into festvis objects. Cheap to import.
"""

from __future__ import annotations

import argparse
import sys

from ._common import fps_type

VIEWS = ("front", "profile", "three-quarter")
BACKENDS = ("moderngl", "pyrender")
#: The camera framings (festvis.render.FRAMINGS, here without importing the renderer).
FRAMES = ("shoulders", "head", "face", "mouth")
#: The default background (festvis.render.animate.BACKGROUND_HEX).
BACKGROUND = "#6b737a"


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> ``(640, 480)``: the one frame-size rule, named ``--size``."""
    from ..options import parse_size as parse

    return parse(text, "--size")


def add_look_arguments(parser: argparse.ArgumentParser, *, size: str = "640x480",
                       antialias: str = "fxaa") -> None:
    """Add ``--view``, ``--size``, ``--background``, ``--backend``, ``--antialias`` ..."""
    parser.add_argument("--view", choices=VIEWS, default="front",
                        help="camera: front (default), profile (from the speaker's right) or "
                             "three-quarter")
    parser.add_argument("--frame", choices=FRAMES, default="shoulders",
                        help="what the camera frames: head and shoulders (default; the head "
                             "spans 45%% of the width), the whole head, the face (crown to "
                             "chin) or the mouth (close-up)")
    parser.add_argument("--size", default=size, metavar="WxH",
                        help="frame size in pixels (default: %(default)s)")
    parser.add_argument("--background", default=BACKGROUND, metavar="COLOR",
                        help="background colour: a name, #rrggbb or R,G,B, or transparent "
                             "(PNG frames and .webm: an alpha channel; default: %(default)s, "
                             "a neutral grey)")
    parser.add_argument("--backend", choices=BACKENDS, default="moderngl",
                        help="renderer: moderngl (default, fastest) or pyrender (needs the "
                             "extra festvis[pyrender])")
    parser.add_argument("--antialias", choices=("fxaa", "msaa", "none"), default=antialias,
                        help="edge smoothing: fxaa (fast post-process), msaa (multisampling, "
                             "sharpest, slower on a CPU) or none (default: %(default)s)")
    parser.add_argument("--samples", type=int, default=4, metavar="N",
                        help="samples per pixel with --antialias msaa (default: %(default)s)")
    parser.add_argument("--shading", choices=("vertex", "pixel"), default="vertex",
                        help="lighting per vertex (default, fast) or per pixel (as pyrender)")


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, e.g. 1.5, not {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected seconds, 0 or more, not {text!r}")
    return value


def add_video_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--fps``, ``--crf``, ``--preset``, ``--no-blinks`` ..."""
    parser.add_argument("--no-blinks", dest="blinks", action="store_false",
                        help="keep the eyes open: no seeded blinks (default: about 17 a "
                             "minute, the same in every run; curves are never affected)")
    parser.add_argument("--blink-seed", type=int, default=0, metavar="N",
                        help="seed of the blink schedule (default: %(default)s)")
    parser.add_argument("--fps", type=fps_type, default=25.0, metavar="N",
                        help="frames per second: a number or a fraction as ffmpeg takes it "
                             "(30000/1001, ntsc; default: %(default)s)")
    parser.add_argument("--start", type=_seconds, default=0.0, metavar="S",
                        help="render from this time in seconds (as ffmpeg -ss; default: 0)")
    parser.add_argument("--end", type=_seconds, default=None, metavar="S",
                        help="render up to this time in seconds (as ffmpeg -to; default: the "
                             "end)")
    overwrite = parser.add_mutually_exclusive_group()
    overwrite.add_argument("-y", dest="overwrite", action="store_const", const=True,
                           default=None,
                           help="replace an existing output (as ffmpeg -y; the default, "
                                "festvis never asks)")
    overwrite.add_argument("-n", dest="overwrite", action="store_const", const=False,
                           help="never replace an existing output: stop with an error "
                                "before any work (as ffmpeg -n)")
    parser.add_argument("--crf", type=int, default=18, metavar="N",
                        help="H.264 quality, 0 (lossless) .. 51; 18 is visually lossless "
                             "(default: %(default)s)")
    parser.add_argument("--preset", default="veryfast",
                        choices=("ultrafast", "superfast", "veryfast", "faster", "fast",
                                 "medium", "slow", "slower", "veryslow"),
                        help="H.264 encoder speed against file size (default: %(default)s)")
    parser.add_argument("--threads", type=int, default=1, metavar="N",
                        help="H.264 encoder threads (default: %(default)s, the same bytes on "
                             "every machine; the bytes depend on the number)")


def check_overwrite(args: argparse.Namespace) -> None:
    """``-n``: refuse an output that exists, before any work (ffmpeg's "already exists")."""
    from pathlib import Path

    from ..errors import UsageError

    output = getattr(args, "output", None)
    if getattr(args, "overwrite", None) is False and output and Path(output).exists():
        raise UsageError(f"{output} already exists and -n says never to replace it "
                         f"(-y or no -n replaces it)")


def look_from_args(args: argparse.Namespace):
    """Return the :class:`festvis.render.RenderOptions` the options ask for.

    Also applies ``-n`` (:func:`check_overwrite`): every command that renders calls
    this before any work.
    """
    from ..options import CLI_NAMES, LimitError
    from ..render import RenderOptions, parse_color

    check_overwrite(args)
    transparent = args.background.strip().lower() in ("transparent", "none")
    try:
        return RenderOptions(view=args.view, framing=args.frame, size=parse_size(args.size),
                             background=(1.0, 1.0, 1.0) if transparent
                             else parse_color(args.background), backend=args.backend,
                             antialias=args.antialias, samples=args.samples,
                             shading=args.shading, transparent=transparent,
                             blinks=getattr(args, "blinks", True),
                             blink_seed=getattr(args, "blink_seed", 0))
    except LimitError as exc:
        raise exc.named(CLI_NAMES) from None


def encoder_from_args(args: argparse.Namespace):
    """Return the :class:`festvis.render.EncoderSettings` the options ask for."""
    from ..options import VideoOptions
    from ..render import EncoderSettings

    video = VideoOptions.from_args(args)
    # festvis's sub-pixel refinement goes with its default preset; another preset is
    # taken whole, as x264 defines it
    subme = EncoderSettings.subme if video.preset == EncoderSettings.preset else None
    return EncoderSettings(crf=video.crf, preset=video.preset, threads=video.threads,
                           subme=subme)


def curves_from_args(utt, model, args: argparse.Namespace):
    """Compute the curves of ``utt`` with the model, map and coarticulation options."""
    from ..api import compute_curves
    from ..coarticulation import parse_params
    from ..options import CurveOptions
    from ..visemes import load_viseme_map

    opts = CurveOptions.from_args(args, parse_params(args.param))
    vmap = load_viseme_map(opts.viseme_map)
    if opts.rounding_lead_ms is not None:  # --rounding-lead in place of the map's lead
        vmap = vmap.with_rounding_lead(opts.rounding_lead_ms)
    return compute_curves(utt, head=model, viseme_map=vmap,
                          coarticulation=opts.coarticulation, fps=opts.fps,
                          params=opts.params or {})


def audio_note(audio, source: str, kind: str) -> str:
    """The note that names the soundtrack a render actually uses.

    Parameters
    ----------
    audio
        The sound file handed to the renderer, or ``None``.
    source
        Where it comes from (``"speech.wav (--audio)"``, ``"MBROLA de1 speech"``) or,
        without audio, why there is none (``"--silent"``).
    kind
        The output kind (:func:`festvis.render.video.output_kind`): only a video
        carries sound.
    """
    if audio is None:
        return f"audio: none ({source})" if source else "audio: none"
    what = source or str(audio)
    if kind != "video":
        return f"audio: none ({kind.upper()} output has no sound track; {what} not used)"
    return f"audio: {what}"


def render_and_report(curves, model, output: str, args: argparse.Namespace, *,
                      audio=None, audio_source: str = "",
                      notes: list[str] | None = None) -> int:
    """Render ``curves`` to ``output`` and print the notes and a one-line summary.

    ``audio_source`` says where ``audio`` comes from, or why there is none; the
    notes name the audio actually used (:func:`audio_note`).
    """
    import warnings

    from ..api import write_video
    from ..frames import fps_text
    from ..render import TimelineWarning
    from ..render.video import output_kind

    options = look_from_args(args)
    encoder = encoder_from_args(args)
    kind = output_kind(output)
    notes = [*(notes or []), audio_note(audio, audio_source, kind)]
    if kind != "video":
        audio = None  # frames and GIFs carry no sound; the note above says so
    with warnings.catch_warnings():
        # the mismatch is reported below as a note, once
        warnings.simplefilter("ignore", TimelineWarning)
        result = write_video(curves, output, audio=audio, head=model, options=options,
                             encoder=encoder, quiet=args.quiet,
                             start=getattr(args, "start", 0.0), end=getattr(args, "end", None))
    if not args.quiet:
        for note in [*notes, *result.notes]:
            print(f"festvis: note: {note}", file=sys.stderr)
        t = result.timeline
        sound = ""
        if audio is not None and result.kind == "video":
            sound = " with audio"
        print(f"festvis: {t.n_frames} frames ({t.duration:.2f} s at {fps_text(t.fps)} fps, "
              f"{curves.coarticulation}, map {curves.viseme_map}){sound} -> {output}",
              file=sys.stderr)
    return 0
