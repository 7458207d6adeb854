"""``festvis segments``: print a segmentation as festvis reads it.

The first tool to reach for with a new file: it shows the detected format and
phone set, every segment with its times, source label and canonical German
SAMPA phone, and the notes (gaps filled, zero-length phones, unknown phones
mapped by their features).
"""

from __future__ import annotations

import argparse
import json
import sys

from ..segments import FIRST_SEGMENT
from ._common import add_input_arguments, load_input

NAME = ("segments",)
HELP = "print the normalized phone segmentation of a file (format and phone set detected)"

OUTPUT_FORMATS = ("table", "tsv", "json")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the input options and ``--output-format``."""
    add_input_arguments(parser)
    parser.add_argument("--output-format", choices=OUTPUT_FORMATS, default="table",
                        help="table (default, for reading), tsv (one segment a line, with a "
                             "header) or json")


def _rows(utt):
    for k, s in enumerate(utt.segments, start=FIRST_SEGMENT):
        pitch = " ".join(f"({p:g},{f:g})" for p, f in s.pitch)
        yield k, s, pitch


def format_table(utt) -> str:
    """The segmentation as an aligned text table with a header and the notes."""
    out = [f"# source: {utt.source}", f"# format: {utt.format}", f"# phone set: {utt.phoneset}",
           f"# segments: {len(utt.segments)}, duration: {utt.duration:.3f} s"]
    if utt.words:
        out.append("# words: " + " ".join(w.text for w in utt.words))
    if utt.audio is not None:
        out.append(f"# audio: {utt.audio}")
    labels = [repr(s.label) if s.label.strip() != s.label or not s.label else s.label
              for s in utt.segments]
    wl = max([5, *(len(lab) for lab in labels)])
    out.append(f"{'#':>4}  {'start':>8}  {'end':>8}  {'dur_ms':>7}  {'label':<{wl}}  "
               f"{'phone':<5}  {'line':>5}  pitch")
    for (k, s, pitch), lab in zip(_rows(utt), labels, strict=True):
        line = "" if s.line is None else str(s.line)
        out.append(f"{k:>4}  {s.start:>8.4f}  {s.end:>8.4f}  {1000 * s.duration:>7.1f}  "
                   f"{lab:<{wl}}  {s.phone or '':<5}  {line:>5}  {pitch}".rstrip())
    out.extend(f"# note: {n}" for n in utt.notes)
    return "\n".join(out) + "\n"


def format_tsv(utt) -> str:
    """One segment a line: segment, start, end, duration, label, phone, line, pitch.

    Times in seconds, named as in the JSON (``start``/``end``); segments numbered
    from 1, as everywhere in festvis (:data:`festvis.segments.FIRST_SEGMENT`).
    """
    out = ["segment\tstart\tend\tduration\tlabel\tphone\tline\tpitch"]
    for k, s, pitch in _rows(utt):
        label = s.label.replace("\t", " ").replace("\n", " ")
        out.append(f"{k}\t{s.start:.6f}\t{s.end:.6f}\t{s.duration:.6f}\t{label}\t"
                   f"{s.phone or ''}\t{'' if s.line is None else s.line}\t{pitch}")
    return "\n".join(out) + "\n"


def to_json(utt) -> dict:
    """A JSON-ready dict of the utterance (times in seconds)."""
    return {
        "source": utt.source,
        "format": utt.format,
        "phoneset": utt.phoneset,
        "duration_s": utt.duration,
        "segments": [{"label": s.label, "phone": s.phone, "start": s.start, "end": s.end,
                      "line": s.line, "pitch": [list(p) for p in s.pitch]}
                     for s in utt.segments],
        "words": [{"text": w.text, "start": w.start, "end": w.end} for w in utt.words],
        "audio": None if utt.audio is None else str(utt.audio),
        "notes": list(utt.notes),
    }


def run(args: argparse.Namespace) -> int:
    """Read, canonicalize and print the segmentation; return 0."""
    utt = load_input(args)
    if args.output_format == "json":
        text = json.dumps(to_json(utt), ensure_ascii=False, indent=1) + "\n"
    elif args.output_format == "tsv":
        text = format_tsv(utt)
    else:
        text = format_table(utt)
    sys.stdout.write(text)
    if args.output_format != "table" and utt.notes and not getattr(args, "quiet", False):
        for note in utt.notes:
            print(f"festvis: note: {note}", file=sys.stderr)
    return 0
