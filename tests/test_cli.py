"""The command line's frame: help, version, error handling."""

from __future__ import annotations

import subprocess
import sys

from festvis import __version__
from festvis.cli import COMMAND_MODULES, main


def test_version_is_printed(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert __version__ in capsys.readouterr().out


def test_every_command_module_exists():
    import importlib

    for name in COMMAND_MODULES:
        module = importlib.import_module(f"festvis.commands.{name}")
        assert module.HELP and callable(module.run) and callable(module.add_arguments)


def test_help_does_not_import_heavy_libraries():
    code = (
        "import sys; from festvis.cli import build_parser; build_parser().format_help();"
        "heavy = [m for m in ('moderngl', 'imageio', 'matplotlib', 'OpenGL', 'trimesh', 'praatio',"
        " 'scipy', 'pyrender', 'dask') if m in sys.modules]; print(heavy); sys.exit(bool(heavy))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_bad_option_is_one_error_line_with_status_2(capsys):
    try:
        main(["keyframes", "x.pho", "--fps", "abc"])
    except SystemExit as exc:
        assert exc.code == 2
    else:  # pragma: no cover - the parser must stop
        raise AssertionError("no SystemExit")
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("festvis: error: keyframes: argument --fps: expected frames per "
                          "second as a number (25, 29.97), a fraction (30000/1001)")
    assert "festvis keyframes --help" in err
