"""``festvis batch MANIFEST -o OUTDIR``: stimuli for perception experiments from a manifest."""

from __future__ import annotations

import argparse
import sys

from ._common import add_head_argument

NAME = ("batch",)
HELP = "make many stimuli from a manifest (CSV or JSON Lines), resumable, in parallel"

_EPILOG = """\
manifest columns (CSV header or JSON keys; only id and input are required):
{columns}

Outputs: OUTDIR/ID.mp4, OUTDIR/ID.wav (conditions with sound), OUTDIR/ID.item.json
(configuration hash and file hashes), OUTDIR/results.csv and results.json, and with
--lists K OUTDIR/lists/list_01.csv ... A rerun makes only the items that are missing
or whose configuration changed. Exit status: 0 all made or up to date, 1 some rows
failed (each reported), 2 the manifest or the options are unusable.
"""


def _epilog() -> str:
    import textwrap

    from ..batch.manifest import COLUMNS

    lines = []
    for name, doc in COLUMNS.items():
        wrapped = textwrap.wrap(doc, 62)
        lines.append(f"  {name:<15} {wrapped[0]}")
        lines.extend(f"  {'':<15} {w}" for w in wrapped[1:])
    return _EPILOG.format(columns="\n".join(lines))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``festvis batch``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _epilog()
    parser.add_argument("manifest", metavar="MANIFEST", help="CSV or JSON Lines file")
    parser.add_argument("-o", "--output", "--outdir", dest="outdir", required=True,
                        metavar="OUTDIR", help="output directory (created if missing)")
    parser.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                        help="local worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the items on the Dask cluster at ADDRESS (tcp://host:8786); "
                        "OUTDIR must be reachable by every worker")
    parser.add_argument("--lists", type=int, default=0, metavar="K",
                        help="also write K counterbalanced presentation lists (Williams design "
                        "over the conditions) into OUTDIR/lists")
    parser.add_argument("--lists-seed", type=int, default=0, metavar="SEED",
                        help="seed of the presentation lists (default 0)")
    parser.add_argument("--force", action="store_true",
                        help="make every item again, even those up to date")
    parser.add_argument("--check", action="store_true",
                        help="only check the manifest and say what would be made")
    defaults = parser.add_argument_group("defaults for empty cells")
    add_head_argument(defaults, "head model file (default: the bundled generic head)")
    defaults.add_argument("--coarticulation", default="cohen-massaro", metavar="NAME",
                          help="coarticulation model (default %(default)s)")
    defaults.add_argument("--map", dest="viseme_map", default="default", metavar="NAME",
                          help="viseme map name or .toml file (default %(default)s)")
    defaults.add_argument("--view", default="front",
                          help="front, profile or three-quarter (default %(default)s)")
    defaults.add_argument("--size", default="640x480", metavar="WxH",
                          help="frame size in pixels (default 640x480)")
    defaults.add_argument("--fps", type=float, default=25.0,
                          help="frames per second (default %(default)g)")
    defaults.add_argument("--condition", choices=("av", "v", "a"), default="av",
                          help="default %(default)s")
    defaults.add_argument("--tts", default="espeak",
                          help="espeak, festival or festival:VOICE (default %(default)s)")
    defaults.add_argument("--backend", default="moderngl",
                          help="renderer backend, for every item (default %(default)s)")
    defaults.add_argument("--antialias", metavar="MODE",
                          help="the renderer's antialiasing: fxaa, msaa or none (default: "
                          "the renderer's)")
    defaults.add_argument("--no-blinks", dest="blinks", action="store_false",
                          help="keep every item's eyes open (default: seeded blinks, about "
                          "17 a minute, as festvis render)")
    defaults.add_argument("--phoneset", metavar="NAME",
                          help="phone set of segmentation inputs (default: detected)")
    defaults.add_argument("--unknown", choices=("error", "warn"), default="error",
                          help="a phone the phone set does not know: fail the row (default), "
                          "or map it by its features and note it in the record")


def run(args: argparse.Namespace) -> int:
    """Run the batch; print failures as they happen and a summary at the end."""
    from pathlib import Path

    from ..batch import Defaults, default_jobs, run_batch

    # paths on the command line are relative to the working directory, not the manifest
    model = None if args.head is None else str(Path(args.head).absolute())
    vmap = args.viseme_map
    if vmap.lower().endswith(".toml") or "/" in vmap:
        vmap = str(Path(vmap).absolute())
    defaults = Defaults(model=model, coarticulation=args.coarticulation,
                        viseme_map=vmap, view=args.view, size=args.size,
                        fps=args.fps, condition=args.condition, tts=args.tts,
                        backend=args.backend, phoneset=args.phoneset, unknown=args.unknown,
                        antialias=args.antialias, blinks=args.blinks)

    def on_failure(where: str, reason: str) -> None:
        print(f"festvis batch: {where}: failed: {reason}", file=sys.stderr)

    report = run_batch(args.manifest, args.outdir,
                       jobs=args.jobs if args.jobs is not None else default_jobs(),
                       scheduler=args.scheduler, force=args.force, lists=args.lists,
                       lists_seed=args.lists_seed, defaults=defaults, check=args.check,
                       quiet=args.quiet, debug=args.debug, on_failure=on_failure)
    if not args.quiet:
        for note in report.notes:
            print(f"festvis batch: note: {note}", file=sys.stderr)
        if report.removed_temporaries:
            print(f"festvis batch: removed {len(report.removed_temporaries)} half-written "
                  "file(s) of an interrupted run", file=sys.stderr)
    where = f"; results in {report.results[0]}" if report.results else ""
    print(f"festvis batch: {report.summary()}{where}", file=sys.stderr)
    return 1 if report.failed else 0
