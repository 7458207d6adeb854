"""The front door: ``import festvis`` is cheap and flat; its docstring examples run; the
README's Python API example (read -> curves -> MP4 in under ten lines, one import) runs."""

from __future__ import annotations

import doctest
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

import festvis

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"

#: Modules whose docstring examples are part of the documentation of the front door.
DOCTEST_MODULES = ("festvis.api", "festvis.frames", "festvis.wav", "festvis.fields",
                   "festvis.options", "festvis.visemes.map", "festvis.visemes.placement")


def test_import_festvis_is_cheap_and_the_names_resolve_lazily():
    code = ("import sys, festvis; heavy = [m for m in ('numpy', 'moderngl', 'imageio', "
            "'matplotlib', 'scipy') if m in sys.modules]; print(heavy, sorted(festvis.__all__))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout
    assert out.startswith("[] ")
    for name in festvis.__all__:
        assert getattr(festvis, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = festvis.nope


def test_every_name_of_the_front_door_is_in_all():
    assert set(festvis.__all__) == {"__version__", *festvis._EXPORTS}
    assert issubclass(festvis.InputError, festvis.FestvisError)


@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, extraglobs={"festvis_test_data": DATA},
                             optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0


def _readme_example() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    match = re.search(r"<!-- python-api-example -->\n```python\n(.*?)```", text, re.S)
    assert match, "README has no Python API example"
    return match.group(1)


def test_the_readme_example_reads_computes_curves_and_writes_an_mp4(tmp_path):
    code = _readme_example()
    lines = [ln for ln in code.splitlines() if ln.strip() and not ln.startswith("#")]
    assert len(lines) < 10
    assert [ln for ln in lines if ln.startswith(("import", "from"))] == ["import festvis"]
    (tmp_path / "tests" / "data").mkdir(parents=True)
    src = DATA / "guten_tag_paper.pho"
    (tmp_path / "tests" / "data" / src.name).write_bytes(src.read_bytes())
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert re.fullmatch(r"\(\d+, 6\)\n", proc.stdout)
    from festvis.render.probe import probe

    info = probe(tmp_path / "guten_tag.mp4")
    utt = festvis.read(src)
    assert info.n_frames == round(utt.duration * 25)
    assert info.codecs("video") == ["h264"]
