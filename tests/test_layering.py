"""The layering of the package, checked on the source (every import, also those inside
functions and under ``TYPE_CHECKING``):

- the readers know no model, renderer, curves or command line;
- no stage imports the command line (``festvis.commands``, ``festvis.cli``);
- the renderer knows alpha (parameter frames), not visemes, curves or coarticulation;
- the ground floor (errors, frames, WAV I/O, file fields, options) imports no stage;
- ``compare`` does not import ``fit`` (fit builds on compare, not the other way).

The rules are data (:data:`RULES`); a new import that breaks one fails here with the file,
line and the rule.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "festvis"

#: (name, modules the rule is about, modules they must not import).
RULES: list[tuple[str, tuple[str, ...], tuple[str, ...]]] = [
    ("readers know no model, render, curves or CLI", ("festvis.readers",),
     ("festvis.model", "festvis.render", "festvis.curves", "festvis.coarticulation",
      "festvis.visemes", "festvis.commands", "festvis.cli", "festvis.api")),
    ("stages never import the command line", ("festvis",),
     ("festvis.commands", "festvis.cli")),
    ("render knows alpha, not visemes", ("festvis.render",),
     ("festvis.visemes", "festvis.curves", "festvis.coarticulation", "festvis.commands",
      "festvis.api")),
    ("the ground floor imports no stage",
     ("festvis.errors", "festvis.frames", "festvis.wav", "festvis.fields", "festvis.options",
      "festvis.fileio", "festvis.segments"),
     ("festvis.readers", "festvis.phonesets", "festvis.visemes", "festvis.model",
      "festvis.coarticulation", "festvis.curves", "festvis.render", "festvis.commands",
      "festvis.api", "festvis.batch", "festvis.compare", "festvis.fit")),
    ("compare does not import fit", ("festvis.compare",), ("festvis.fit",)),
]

#: The command line itself may import the commands.
CLI = ("festvis.commands", "festvis.cli", "festvis.__main__")


def module_name(path: Path, root: Path = PACKAGE) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, root: Path = PACKAGE) -> list[tuple[int, str]]:
    """Every module ``path`` imports (absolute names), with its line."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            out.append((node.lineno, target))
            out += [(node.lineno, f"{target}.{a.name}") for a in node.names]
    return out


def within(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def violations(root: Path = PACKAGE) -> list[str]:
    found = []
    for path in sorted(root.rglob("*.py")):
        name = module_name(path, root)
        for rule, about, banned in RULES:
            if not within(name, about) or (rule.startswith("stages") and within(name, CLI)):
                continue
            for line, target in imports(path, root):
                if within(target, banned):
                    found.append(f"{path.relative_to(root.parent)}:{line}: {name} imports "
                                 f"{target} ({rule})")
    return sorted(set(found))


def test_the_layering_holds():
    found = violations()
    assert not found, "layering broken:\n" + "\n".join(found)


def test_a_wrong_import_is_caught(tmp_path):
    pkg = tmp_path / "festvis"
    (pkg / "readers").mkdir(parents=True)
    (pkg / "render").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "readers" / "__init__.py").write_text("")
    (pkg / "readers" / "bad.py").write_text("def f():\n    from ..commands import _common\n")
    (pkg / "render" / "__init__.py").write_text("from ..visemes import n_frames\n")
    found = violations(pkg)
    assert any("festvis/readers/bad.py:2: festvis.readers.bad imports festvis.commands"
               in v and "readers know no" in v for v in found)
    assert any("festvis/render/__init__.py:1" in v and "render knows alpha" in v for v in found)


@pytest.mark.parametrize("text", ["from festvis.commands import _common\n",
                                  "import festvis.cli\n"])
def test_absolute_imports_count_too(tmp_path, text):
    pkg = tmp_path / "festvis"
    (pkg / "model").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "model" / "x.py").write_text(text)
    assert violations(pkg)
