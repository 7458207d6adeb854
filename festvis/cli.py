"""The ``festvis`` command line.

Each command lives in its own module in :mod:`festvis.commands`, which defines

``NAME``
    the command words, e.g. ``("segments",)`` or ``("model", "info")``;
``HELP``
    one line for ``festvis --help``;
``add_arguments(parser)``
    its options (cheap: no heavy imports at module level);
``run(args) -> int``
    the work; heavy libraries are imported here.

User mistakes raise :class:`festvis.errors.FestvisError`; :func:`main` prints
them as one line and exits with status 2.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import signal
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import NoReturn

from . import __version__
from .errors import FestvisError

#: The command modules, in the order ``festvis --help`` lists them.
COMMAND_MODULES = (
    "say",
    "render",
    "segments",
    "keyframes",
    "curves",
    "compare",
    "fit",
    "batch",
    "festival",
    "festival_plugin",
    "individualize",
    "annotate",
    "build_model",
    "model_info",
    "model_export",
    "export",
    "player",
    "model_show",
)


def _load_commands() -> list[ModuleType]:
    modules = []
    for name in COMMAND_MODULES:
        try:
            modules.append(importlib.import_module(f"festvis.commands.{name}"))
        except ModuleNotFoundError as exc:  # pragma: no cover - only while a command is missing
            if exc.name != f"festvis.commands.{name}":
                raise
    return modules


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like festvis's other errors.

    argparse prints the whole usage before the message; a festvis user gets
    ``festvis: error: COMMAND: MESSAGE (see 'festvis COMMAND --help')`` and
    status 2 instead, for a misspelt option as for a malformed file.
    """

    def error(self, message: str) -> NoReturn:
        words = self.prog.split(maxsplit=1)
        where = f"{words[1]}: " if len(words) > 1 else ""
        self.exit(2, f"festvis: error: {where}{message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every command and sub-command."""
    parser = _Parser(
        prog="festvis",
        description="festvis: a talking 3D head for Festival/MBROLA output, Praat TextGrids "
        "and German text.",
    )
    parser.add_argument("--version", action="version", version=f"festvis {__version__}")
    _add_global_arguments(parser)
    top = parser.add_subparsers(dest="command", metavar="COMMAND")
    groups: dict[str, argparse._SubParsersAction] = {}
    for module in _load_commands():
        words = module.NAME
        if len(words) == 1:
            sub = top.add_parser(words[0], help=module.HELP, description=module.HELP)
        else:
            if words[0] not in groups:
                group = top.add_parser(words[0], help=f"{words[0]} commands")
                groups[words[0]] = group.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
                group.set_defaults(_group_parser=group)
            sub = groups[words[0]].add_parser(words[1], help=module.HELP, description=module.HELP)
        _add_global_arguments(sub, default=argparse.SUPPRESS)
        module.add_arguments(sub)
        sub.set_defaults(_run=module.run)
    return parser


def _add_global_arguments(parser: argparse.ArgumentParser, default: object = False) -> None:
    """``-q``/``--quiet`` and ``--debug``: before the command, or after it.

    On a command's parser the default is ``SUPPRESS``, so that an option given before
    the command is not reset by the command's parser.
    """
    parser.add_argument("-q", "--quiet", action="store_true", default=default,
                        help="no progress bars or notes")
    parser.add_argument("--debug", action="store_true", default=default,
                        help="show tracebacks for errors")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    run = getattr(args, "_run", None)
    if run is None:
        group = getattr(args, "_group_parser", parser)
        group.print_help()
        return 2
    from .fileio import check_stop, command_scope

    previous = _terminate_as_interrupt()
    try:
        with command_scope():
            status = int(run(args) or 0)
            check_stop()  # a signal whose interrupt was lost: the command still stops
            return status
    except FestvisError as exc:
        if args.debug:
            raise
        print(f"festvis: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print("festvis: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("festvis: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:
        # the environment, not festvis: a full disk, a read-only or forbidden place
        if args.debug or exc.errno not in _ENVIRONMENT_ERRNOS:
            raise
        from .fileio import user_name

        where = f"{user_name(exc.filename)}: " if isinstance(exc.filename, str) else ""
        print(f"festvis: error: {where}cannot write or read: {exc.strerror}", file=sys.stderr)
        return 2
    finally:
        # whatever a signal cut short between making a temporary and the code that
        # would remove it: every temporary is recorded before it is made
        from .fileio import remove_my_temporaries

        remove_my_temporaries()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous[0])
            signal.signal(signal.SIGINT, previous[1])
            sys.unraisablehook = previous[2]


#: OS errors that are the machine's state, reported as one line like a FestvisError.
_ENVIRONMENT_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES,
                                 errno.EPERM, errno.EFBIG})


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: unwinds like Ctrl-C, so every temporary is removed on the way out."""


def _on_signal(signum: int, frame: object) -> None:
    """SIGTERM and SIGINT: stop the command (:class:`Terminated`, ``KeyboardInterrupt``),
    also where Python drops the exception (:func:`festvis.fileio.request_stop`)."""
    from .fileio import request_stop

    kind = Terminated if signum == signal.SIGTERM else KeyboardInterrupt
    request_stop(kind)
    raise kind()


def _quiet_lost_interrupt(previous):
    """``sys.unraisablehook`` while a command runs: an interrupt that a signal handler
    raised where Python had to drop it is not a traceback for the user (the command
    stops all the same, :func:`festvis.fileio.check_stop`); anything else goes to
    ``previous``."""
    def hook(hook_args) -> None:
        if not isinstance(hook_args.exc_value, KeyboardInterrupt):
            previous(hook_args)
    return hook


def _terminate_as_interrupt():
    """Make SIGTERM clean up as SIGINT does, and neither be lost (main thread only);
    return the old handlers and unraisable hook."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    previous = (signal.signal(signal.SIGTERM, _on_signal),
                signal.signal(signal.SIGINT, _on_signal), sys.unraisablehook)
    sys.unraisablehook = _quiet_lost_interrupt(previous[2])
    return previous


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
