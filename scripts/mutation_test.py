"""Mutation testing: plant one small plausible bug at a time and see whether a test fails.

Each mutant changes one node of a module's syntax tree:

- an arithmetic operator (``+ -``, ``* /``, ``// /``, ``** *``, ``% *``),
- a comparison (``< <=``, ``> >=``, ``== !=``, ``in``/``not in``, ``is``/``is not``),
- a boolean operator (``and or``) or a ``not`` dropped,
- a number (``0 -> 1``, ``1 -> 0``, ``n -> n + 1``, ``x -> 2 x`` for floats) or
  ``True``/``False`` swapped.

Docstrings, annotations, ``raise`` statements (message text), f-strings,
``__all__`` and the keywords of :data:`EQUIVALENT_KEYWORDS` are left alone: a
changed message is a real change but rarely one a test should pin, and they would
swamp the count.

The tree is written back with :func:`ast.unparse` into a copy of the project (the
working tree is never touched); the unmutated ``ast.unparse`` of each module is run
first and must pass. Each mutant runs the module's tests (:data:`TESTS`) with
``pytest -x`` in a forked child of a process that has already imported the heavy
libraries, so a mutant costs its tests and little else; a child that runs past
``--timeout`` counts as killed (a mutant that hangs is caught). With ``--sample N``
a seeded random sample of N mutants is run (stratified by target).

Usage::

    nice -n 15 python scripts/mutation_test.py --sample 120 --seed 0 --timeout 120

prints one line per mutant (``KILLED``/``SURVIVED``/``TIMEOUT``, file:line, change)
and the kill rate per target and overall.
"""

from __future__ import annotations

import argparse
import ast
import copy
import os
import random
import re
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: target (file or package) -> the test files that cover it
TESTS: dict[str, list[str]] = {
    "festvis/visemes": ["tests/test_visemes.py", "tests/test_closure.py"],
    "festvis/visemes.py": ["tests/test_visemes.py", "tests/test_closure.py"],
    "festvis/coarticulation": ["tests/test_coarticulation.py"],
    "festvis/phonesets.py": ["tests/test_phonesets.py", "tests/test_phoneset_prior.py",
                             "tests/test_tiers.py"],
    "festvis/readers": ["tests/test_readers_formats.py", "tests/test_readers_real.py",
                        "tests/test_readers_tools.py", "tests/test_tiers.py"],
}
DEFAULT_TARGETS = ("festvis/visemes", "festvis/coarticulation", "festvis/phonesets.py",
                   "festvis/readers")

#: Keyword arguments whose flip gives an equivalent mutant here: ``zip(..., strict=True)``
#: over sequences equal in length by construction, ``@dataclass(frozen=True)`` (nothing
#: assigns to a frozen instance), and the stable sort's ``kind``.
EQUIVALENT_KEYWORDS = frozenset({"strict", "frozen", "kind"})

BINOPS = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
          ast.FloorDiv: ast.Div, ast.Pow: ast.Mult, ast.Mod: ast.Mult}
CMPOPS = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
          ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.In: ast.NotIn, ast.NotIn: ast.In,
          ast.Is: ast.IsNot, ast.IsNot: ast.Is}
SYMBOL = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//",
          ast.Pow: "**", ast.Mod: "%", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">",
          ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!=", ast.In: "in", ast.NotIn: "not in",
          ast.Is: "is", ast.IsNot: "is not", ast.And: "and", ast.Or: "or"}


@dataclass(frozen=True)
class Mutant:
    """One change: the ``index``-th mutable node of ``path`` (in walk order), ``variant``."""

    target: str
    path: str
    index: int
    line: int
    what: str


def _skipped_nodes(tree: ast.Module) -> set[int]:
    """ids of nodes not to mutate: docstrings, annotations, raise statements, f-strings."""
    skip: set[int] = set()

    def mark(node: ast.AST | None) -> None:
        if node is not None:
            skip.update(id(n) for n in ast.walk(node))

    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) and \
                isinstance(getattr(body[0], "value", None), ast.Constant) and \
                isinstance(body[0].value.value, str):
            mark(body[0])
        if isinstance(node, ast.Raise | ast.JoinedStr | ast.Assert):
            mark(node)
        if isinstance(node, ast.AnnAssign):
            mark(node.annotation)
        if isinstance(node, ast.arg):
            mark(node.annotation)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            mark(node.returns)
        if isinstance(node, ast.keyword) and node.arg in EQUIVALENT_KEYWORDS:
            mark(node)
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            mark(node)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                node.func.attr in ("warn", "append") and any(
                isinstance(a, ast.JoinedStr) for a in node.args):
            mark(node)  # notes and warnings: message text
    return skip


def _variants(node: ast.AST) -> list[tuple[str, ast.AST]]:
    """(description, replacement) for each mutation of ``node`` (may be empty)."""
    out: list[tuple[str, ast.AST]] = []
    if isinstance(node, ast.BinOp) and type(node.op) in BINOPS:
        new = copy.copy(node)
        new.op = BINOPS[type(node.op)]()
        out.append((f"{SYMBOL[type(node.op)]} -> {SYMBOL[type(new.op)]}", new))
    elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in CMPOPS:
        new = copy.copy(node)
        new.ops = [CMPOPS[type(node.ops[0])]()]
        out.append((f"{SYMBOL[type(node.ops[0])]} -> {SYMBOL[type(new.ops[0])]}", new))
    elif isinstance(node, ast.BoolOp):
        new = copy.copy(node)
        new.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        out.append((f"{SYMBOL[type(node.op)]} -> {SYMBOL[type(new.op)]}", new))
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        out.append(("not x -> x", node.operand))
    elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
        out.append((f"{node.value} -> {not node.value}", ast.Constant(not node.value)))
    elif isinstance(node, ast.Constant) and isinstance(node.value, int | float) and \
            not isinstance(node.value, bool):
        v = node.value
        if isinstance(v, int):
            new_v: int | float = {0: 1, 1: 0}.get(v, v + 1)
        else:
            new_v = 1.0 if v == 0 else 2 * v
        out.append((f"{v!r} -> {new_v!r}", ast.Constant(new_v)))
    return out


class _Replace(ast.NodeTransformer):
    def __init__(self, target: ast.AST, replacement: ast.AST) -> None:
        self.target, self.replacement = target, replacement

    def generic_visit(self, node: ast.AST) -> ast.AST:
        if node is self.target:
            return self.replacement
        return super().generic_visit(node)


def _sites(source: str) -> list[tuple[ast.AST, int, str, ast.AST]]:
    tree = ast.parse(source)
    skip = _skipped_nodes(tree)
    sites = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        for what, new in _variants(node):
            sites.append((node, getattr(node, "lineno", 0), what, new))
    return sites


def mutants_of(target: str, path: Path) -> list[Mutant]:
    source = path.read_text(encoding="utf-8")
    rel = path.relative_to(REPO).as_posix()
    return [Mutant(target, rel, i, line, what)
            for i, (_, line, what, _) in enumerate(_sites(source))]


def mutated_source(path: Path, index: int) -> str:
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    skip = _skipped_nodes(tree)
    k = 0
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        for _, new in _variants(node):
            if k == index:
                tree = _Replace(node, new).visit(tree)
                return ast.unparse(ast.fix_missing_locations(tree))
            k += 1
    raise IndexError(index)


def files_of(target: str) -> list[Path]:
    p = REPO / target
    if p.is_dir():
        return sorted(q for q in p.rglob("*.py"))
    if not p.is_file() and p.with_suffix(".py").is_file():  # a package not yet split
        p = p.with_suffix(".py")
    return [p] if p.is_file() else []


def copy_project(dest: Path) -> Path:
    """A copy of the project (package, data, tests) with the real-data corpus beside it."""
    root = dest / "repo"
    ignore = shutil.ignore_patterns(".git", "__pycache__", ".hypothesis", ".pytest_cache",
                                    "*.egg-info", ".venv")
    for name in ("festvis", "lexicon", "viseme_maps", "tests", "scripts"):
        shutil.copytree(REPO / name, root / name, ignore=ignore)
    for name in ("README.md", "pyproject.toml"):
        shutil.copy(REPO / name, root / name)
    shared = REPO.parent / "shared"
    if not shared.exists():
        shared = Path("/work/shared")
    (dest / "shared").symlink_to(shared)
    return root


def run_tests(root: Path, tests: list[str], timeout: float) -> str:
    """'passed', 'failed' or 'timeout' for the tests, in a forked child."""
    pid = os.fork()
    if pid == 0:  # child
        try:
            os.chdir(root)
            sys.path.insert(0, str(root))
            sys.path.insert(0, str(root / "tests"))
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            import pytest

            code = pytest.main(["-q", "-x", "-p", "no:cacheprovider", "-W", "ignore",
                                *tests])
            os._exit(0 if code == 0 else 1)
        except BaseException:
            os._exit(1)
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return "passed" if os.waitstatus_to_exitcode(status) == 0 else "failed"
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return "timeout"
        time.sleep(0.05)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("targets", nargs="*", default=list(DEFAULT_TARGETS))
    parser.add_argument("--sample", type=int, default=0, help="run N mutants (0: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per mutant")
    parser.add_argument("--list", action="store_true", help="only count the mutants")
    parser.add_argument("--rerun", metavar="LOG",
                        help="run only the mutants a previous run's output LOG says survived")
    args = parser.parse_args()

    by_target: dict[str, list[Mutant]] = {}
    for target in args.targets:
        if target not in TESTS:
            parser.error(f"no tests known for {target}; known: {', '.join(TESTS)}")
        for path in files_of(target):
            by_target.setdefault(target, []).extend(mutants_of(target, path))
    total = sum(len(v) for v in by_target.values())
    for target, ms in by_target.items():
        print(f"{target}: {len(ms)} mutants in {len({m.path for m in ms})} files")
    print(f"all: {total} mutants")
    if args.list:
        return 0
    chosen: list[Mutant] = []
    rng = random.Random(args.seed)
    for ms in by_target.values():
        k = len(ms) if not args.sample else max(1, round(args.sample * len(ms) / total))
        chosen += sorted(rng.sample(ms, min(k, len(ms))), key=lambda m: (m.path, m.index))
    if args.rerun:
        # "[n/N] SURVIVED path:line  what  (t s)": the same (path, line, change) again
        wanted = set(re.findall(r"\] SURVIVED (\S+):(\d+)  (.+?)  \(",
                                Path(args.rerun).read_text(encoding="utf-8")))
        every = [m for ms in by_target.values() for m in ms]
        chosen = [m for m in every if (m.path, str(m.line), m.what) in wanted]
        print(f"rerun: {len(chosen)} mutants of {len(wanted)} survivors in {args.rerun}")

    # the heavy imports once, in the parent; the children fork from here
    import numpy  # noqa: F401
    import pytest  # noqa: F401
    import scipy.interpolate
    import scipy.spatial  # noqa: F401
    try:
        import hypothesis  # noqa: F401
        import praatio.textgrid  # noqa: F401
    except ImportError:
        pass
    sys.dont_write_bytecode = True

    results: dict[str, list[tuple[Mutant, str]]] = {}
    with tempfile.TemporaryDirectory(prefix="festvis-mutants-") as tmp:
        root = copy_project(Path(tmp))
        # the unmutated unparse of every file that has a chosen mutant must pass
        for path in sorted({m.path for m in chosen}):
            original = (root / path).read_text(encoding="utf-8")
            (root / path).write_text(ast.unparse(ast.parse(original)), encoding="utf-8")
        for target in by_target:
            status = run_tests(root, TESTS[target], args.timeout * 3)
            if status != "passed":
                print(f"baseline of {target} does not pass ({status}): stopping")
                return 2
        start = time.monotonic()
        for n, m in enumerate(chosen, 1):
            path = root / m.path
            clean = path.read_text(encoding="utf-8")
            path.write_text(mutated_source(REPO / m.path, m.index), encoding="utf-8")
            try:
                t0 = time.monotonic()
                status = run_tests(root, TESTS[m.target], args.timeout)
            finally:
                path.write_text(clean, encoding="utf-8")
            word = {"failed": "KILLED", "timeout": "TIMEOUT", "passed": "SURVIVED"}[status]
            results.setdefault(m.target, []).append((m, word))
            print(f"[{n}/{len(chosen)}] {word:8} {m.path}:{m.line}  {m.what}  "
                  f"({time.monotonic() - t0:.1f} s)", flush=True)
        elapsed = time.monotonic() - start
    print()
    killed_all = 0
    for target, rows in results.items():
        killed = sum(w != "SURVIVED" for _, w in rows)
        killed_all += killed
        print(f"{target}: {killed}/{len(rows)} killed ({100 * killed / len(rows):.0f} %)")
    n = sum(len(r) for r in results.values())
    print(f"all: {killed_all}/{n} killed ({100 * killed_all / max(n, 1):.1f} %) of a sample of "
          f"{n} from {total} mutants, in {elapsed / 60:.1f} min (load average "
          f"{os.getloadavg()[0]:.1f})")
    survivors = [(m, w) for rows in results.values() for m, w in rows if w == "SURVIVED"]
    if survivors:
        print("survivors:")
        for m, _ in survivors:
            print(f"  {m.path}:{m.line}  {m.what}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
