"""Function size in ``festvis/``: no function over 80 lines, none over McCabe complexity 15.

Complexity is measured by ruff's ``C901`` (``max-complexity = 15`` in ``pyproject.toml``);
length by this file (the lines from ``def`` to the function's last line, docstring
included). Functions not yet split are listed in :data:`NOT_YET_SPLIT` (issue 12): the
list may only shrink; a function that is split must leave it, and no other may grow past
the limit.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "festvis"
MAX_LINES = 80

#: Functions over MAX_LINES that are still to be split, by file under festvis/ and name.
#: Empty since issue 12 split the last of them; a new entry needs a reason.
NOT_YET_SPLIT: set[tuple[str, str]] = set()


def long_functions(root: Path = PACKAGE) -> dict[tuple[str, str], int]:
    """Every function over MAX_LINES lines: ``(file under root, name) -> lines``."""
    found = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_LINES:
                    found[(path.relative_to(root).as_posix(), node.name)] = lines
    return found


def test_no_new_function_over_80_lines():
    new = {k: v for k, v in long_functions().items() if k not in NOT_YET_SPLIT}
    assert not new, "functions over 80 lines (split them): " + ", ".join(
        f"{f}:{n} ({v} lines)" for (f, n), v in sorted(new.items()))


def test_the_list_of_functions_not_yet_split_only_shrinks():
    done = sorted(set(NOT_YET_SPLIT) - set(long_functions()))
    assert not done, f"now at most 80 lines, take them off NOT_YET_SPLIT: {done}"


def test_the_length_rule_catches_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    (tmp_path / "m.py").write_text(f"def f():\n{body}\n")
    assert long_functions(tmp_path) == {("m.py", "f"): MAX_LINES + 1}


def _ruff() -> list[str]:
    exe = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(exe).exists():
        pytest.fail("ruff is not installed (it is in the test extra)")
    return [exe]


def test_no_function_over_complexity_15():
    proc = subprocess.run([*_ruff(), "check", "--select", "C901", "--output-format",
                           "concise", str(PACKAGE)], capture_output=True, text=True,
                          cwd=PACKAGE.parent)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_complexity_rule_catches_a_complex_function(tmp_path):
    branches = "\n".join(f"    if x == {i}:\n        return {i}" for i in range(16))
    (tmp_path / "m.py").write_text(f"def f(x):\n{branches}\n    return -1\n")
    proc = subprocess.run([*_ruff(), "check", "--isolated", "--select", "C901",
                           "--config", "lint.mccabe.max-complexity = 15", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 1 and "C901" in proc.stdout
