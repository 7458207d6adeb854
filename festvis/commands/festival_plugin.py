"""``festvis festival-plugin``: where the Festival plugin is, and a snippet that loads it.

``--path`` prints the path of ``festvis.scm`` (for ``(load ...)`` or
``text2wave -eval``). Without it the command prints Scheme lines that load the
plugin and install its hook, ready for ``~/.festivalrc`` or a ``festival -b``
script, with ``festvis_program`` set to this very festvis so that the hook's
renders use the same installation.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

NAME = ("festival-plugin",)
HELP = "print the path of the Festival plugin festvis.scm, or Scheme lines that install it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--path", action="store_true",
                        help="print only the path of festvis.scm")
    parser.add_argument("--dir", metavar="DIR", default="festvis-out",
                        help="directory for the numbered segment/wave files (default: "
                        "festvis-out, made absolute)")
    parser.add_argument("--render", action="store_true",
                        help="also render a video of every utterance (festvis render)")
    parser.add_argument("--stream", metavar="FILE",
                        help="also write the joined segments of all utterances to FILE "
                        "('-' = standard output)")
    parser.add_argument("--save", default="segs,utt,wave", metavar="LIST",
                        help="files per utterance, from segs,utt,wave,pho (default: %(default)s)")
    parser.add_argument("--render-arg", action="append", default=[], metavar="ARG",
                        dest="render_args",
                        help="an option for festvis render, e.g. --render-arg=--view "
                        "--render-arg=profile (repeatable)")


def snippet(directory: str | os.PathLike[str] | None, *, render: bool = False,
            stream: str | None = None, save: tuple[str, ...] = ("segs", "utt", "wave"),
            render_args: tuple[str, ...] = (), program: tuple[str, ...] | None = None) -> str:
    """Return Scheme lines that load ``festvis.scm`` and install its hook.

    Parameters
    ----------
    directory
        Output directory (made absolute), or ``None`` for no per-utterance files.
    render, stream, save, render_args
        The plugin's ``festvis_render``, ``festvis_stream``, ``festvis_save`` and
        ``festvis_render_args``.
    program
        The words that run festvis; default this Python with ``-m festvis``.
    """
    from ..tts.festival import plugin_path, scheme_string

    if program is None:
        program = (sys.executable, "-m", "festvis")
    words = " ".join(scheme_string(w) for w in program)
    lines = [
        ";; festvis plugin (from `festvis festival-plugin`); load it after the voice is",
        ";; selected or from ~/.festivalrc: it re-adds itself when a voice resets the hooks.",
        f"(load {scheme_string(str(plugin_path()))})",
        f"(set! festvis_program (list {words}))",
        f"(set! festvis_save '({' '.join(save)}))",
    ]
    if render_args:
        quoted = " ".join(map(scheme_string, render_args))
        lines.append(f"(set! festvis_render_args (list {quoted}))")
    if render:
        lines.append("(set! festvis_render t)")
    target = "nil" if directory is None else scheme_string(str(Path(directory).absolute()))
    lines.append(f"(festvis.install {target})")
    if stream is not None:
        s = stream if stream == "-" else str(Path(stream).absolute())
        lines.append(f"(festvis.stream {scheme_string(s)})")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from ..errors import UsageError
    from ..tts.festival import plugin_path

    if args.path:
        print(plugin_path())
        return 0
    save = tuple(s.strip() for s in args.save.split(",") if s.strip())
    bad = [s for s in save if s not in ("segs", "utt", "wave", "pho")]
    if bad or not save:
        raise UsageError(f"--save: unknown file kind(s) {', '.join(bad) or '(none given)'}; "
                         "expected a comma-separated list of segs, utt, wave, pho")
    if Path(args.dir).exists() and not Path(args.dir).is_dir():
        raise UsageError(f"--dir {args.dir}: exists and is not a directory")
    if args.render and ("wave" not in save or not {"segs", "utt"} & set(save)):
        raise UsageError("--render needs wave and segs or utt in --save")
    sys.stdout.write(snippet(args.dir, render=args.render, stream=args.stream, save=save,
                             render_args=tuple(args.render_args)))
    return 0
