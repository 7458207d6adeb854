"""``festvis keyframes``: the key-frame table of an utterance.

For every key frame: the video frame(s) and time(s), the segment's phone, the
chosen corpus viseme (``/utu/`` for a consonant in the /u_u/ context, ``u:`` for
a sustained vowel, ``_`` for the rest position) and its six articulatory
parameters. With ``--map paper`` this is the table of the paper's section 4.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..parameters import PARAMS
from ..segments import FIRST_SEGMENT
from ._common import add_head_argument, add_input_arguments, fps_type, load_input

NAME = ("keyframes",)
HELP = "print the key frames of a segmentation: frame, time, phone, viseme, alpha"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input options, ``--map``, ``--fps``, ``--head``, ``--first-frame``, ``-o``."""
    add_input_arguments(parser)
    parser.add_argument("--map", default="default", metavar="MAP",
                        help="viseme map: a name in viseme_maps/ (default, paper) or a .toml "
                             "file (default: %(default)s)")
    parser.add_argument("--fps", type=fps_type, default=25.0, metavar="N",
                        help="video frame rate in frames/s (default: %(default)s)")
    add_head_argument(parser)
    parser.add_argument("--first-frame", type=int, choices=(0, 1), default=0,
                        help="number of the first frame: 0 (festvis, default) or 1 (as the "
                             "paper counts)")
    parser.add_argument("-o", "--output", default=None, metavar="FILE",
                        help="write the table as .csv, .tsv or .json instead of printing it")


def _span(a, b, fmt):
    return fmt(a) if a == b else f"{fmt(a)}-{fmt(b)}"


def rows(targets, fps: float, first: int = 0):
    """One dict per key frame (frames numbered from ``first``)."""
    out = []
    for t in targets:
        if t.frames is not None:
            f0, f1 = t.frames
        else:
            f0, f1 = round(t.time * fps), round(t.end * fps)
        out.append({"frame": f0 + first, "last_frame": f1 + first, "time": t.time,
                    "end": t.end, "phone": t.phone, "viseme": t.label, "role": t.role,
                    "segment": t.segment + FIRST_SEGMENT, "alpha": [float(a) for a in t.alpha]})
    return out


def format_table(table, header_notes=()) -> str:
    """An aligned text table."""
    lines = [f"# {n}" for n in header_notes]
    lines.append(f"{'frame':>9}  {'time':>13}  {'phone':<5}  {'viseme':<7}  "
                 + "  ".join(f"{p:>7}" for p in PARAMS))
    for r in table:
        frame = _span(r["frame"], r["last_frame"], str)
        time = _span(r["time"], r["end"], lambda x: f"{x:.3f}")
        lines.append(f"{frame:>9}  {time:>13}  {r['phone']:<5}  {r['viseme']:<7}  "
                     + "  ".join(f"{a:>7.3f}" for a in r["alpha"]))
    return "\n".join(lines) + "\n"


def format_delimited(table, sep: str) -> str:
    """CSV or TSV: frame, last_frame, time, end, phone, viseme, role, segment, alpha..."""
    head = ["frame", "last_frame", "time", "end", "phone", "viseme", "role", "segment", *PARAMS]
    lines = [sep.join(head)]
    for r in table:
        lines.append(sep.join([str(r["frame"]), str(r["last_frame"]), f"{r['time']:.6f}",
                               f"{r['end']:.6f}", r["phone"], r["viseme"], r["role"],
                               str(r["segment"]), *(f"{a:.6f}" for a in r["alpha"])]))
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Print (or write) the key-frame table."""
    from pathlib import Path

    from ..errors import UsageError
    from ..fileio import write_text_atomic
    from ..frames import check_fps
    from ..model import load_model
    from ..visemes import load_viseme_map, select_targets

    suffix = Path(args.output).suffix.lower() if args.output else None
    if suffix not in (None, ".csv", ".tsv", ".json"):
        raise UsageError(f"{args.output}: the key-frame table is written as .csv, .tsv or "
                         ".json")
    check_fps(args.fps, "--fps")
    vmap = load_viseme_map(args.map)
    model = load_model(args.head)
    utt = load_input(args)
    targets = select_targets(utt, vmap, args.fps, model)
    table = rows(targets, args.fps, args.first_frame)
    if suffix == ".json":
        text = json.dumps({"source": utt.source, "viseme_map": vmap.name, "fps": args.fps,
                           "first_frame": args.first_frame, "params": list(PARAMS),
                           "keyframes": table}, indent=1) + "\n"
    elif suffix in (".csv", ".tsv"):
        text = format_delimited(table, "," if suffix == ".csv" else "\t")
    else:
        from ..frames import n_frames

        notes = [f"source: {utt.source}", f"viseme map: {vmap.name}",
                 f"fps: {args.fps:g}, frames: {n_frames(utt.duration, args.fps)} "
                 f"(first frame {args.first_frame})"]
        if not args.quiet:
            notes += [f"note: {n}" for n in utt.notes]
        text = format_table(table, notes)
    if args.output:
        write_text_atomic(args.output, text)
        if not args.quiet:
            # as curves -o: the notes, then one line saying what went where
            for note in utt.notes:
                print(f"festvis: note: {note}", file=sys.stderr)
            print(f"festvis: {len(table)} key frames (map {vmap.name}, {args.fps:g} fps, "
                  f"first frame {args.first_frame}, segments from {FIRST_SEGMENT}) -> "
                  f"{args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
