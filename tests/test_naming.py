"""One name per concept: ``--head`` is a head model file and ``--coarticulation`` a
coarticulation model in every command and manifest; the old spellings are one-line errors
that name the new one; ``-q`` and ``--debug`` work after the command too."""

from __future__ import annotations

from pathlib import Path

import pytest

from festvis.batch import Defaults
from festvis.batch.config import RowFailure, resolve_manifest
from festvis.batch.manifest import read_manifest
from festvis.cli import main
from festvis.errors import InputError

DATA = Path(__file__).parent / "data"
PHO = str(DATA / "lampe.pho")

HEAD_COMMANDS = [
    ["render", PHO, "-o", "x.mp4"],
    ["say", "Hallo", "-o", "x.mp4"],
    ["curves", PHO, "-o", "x.csv"],
    ["keyframes", PHO],
    ["compare", PHO, "-o", "out"],
    ["batch", "m.csv", "-o", "out"],
    ["festival", "-o", "x.mp4"],
    ["individualize", "lm.json", "-o", "x.npz"],
    ["annotate", "front.png", "profile.png", "-o", "lm.json"],
]


@pytest.mark.parametrize("words", HEAD_COMMANDS, ids=lambda w: w[0])
def test_model_for_the_head_is_an_error_naming_head(words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main([*words, "--model", "me.npz"])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert err.count("\n") == 1 and "--model is now --head (a head model file)" in err
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(("words", "old"), [
    (["fit", "refs", "-o", "x.toml"], ["--model", "spline"]),
    (["compare", PHO, "-o", "out"], ["--models", "spline,linear"]),
])
def test_old_coarticulation_spellings_name_the_new_one(words, old, capsys):
    with pytest.raises(SystemExit) as info:
        main([*words, *old])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count("\n") == 1
    assert f"{old[0]} is now --coarticulation" in err


def test_head_and_coarticulation_are_taken_everywhere(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(["curves", PHO, "--coarticulation", "spline", "--head", "missing.npz",
                 "-o", str(out)]) == 2
    assert "missing.npz" in capsys.readouterr().err
    assert main(["-q", "curves", PHO, "--coarticulation", "spline", "-o", str(out)]) == 0


@pytest.mark.parametrize("where", ["before", "after"])
def test_global_options_before_or_after_the_command(where, tmp_path, capsys):
    out = tmp_path / "c.csv"
    args = ["curves", PHO, "-o", str(out)]
    assert main(["-q", *args] if where == "before" else [*args, "-q"]) == 0
    assert capsys.readouterr().err == ""  # quiet: no note, no summary
    with pytest.raises(InputError):  # --debug: the error propagates (a traceback)
        main([*args[:1], str(tmp_path / "missing.pho"), *args[2:], "--debug"])


@pytest.mark.parametrize(("name", "text"), [
    ("m.csv", "id,input,model\na,Hallo,me.npz\n"),
    ("m.jsonl", '{"id": "a", "input": "Hallo", "Model": "me.npz"}\n'),
])
def test_manifest_column_model_is_an_error_naming_head(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=r"column '[mM]odel' is now 'head'"):
        read_manifest(path)


def test_manifest_column_head_is_the_head_model(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("id,input,head\na,Hallo,missing.npz\n", encoding="utf-8")
    items = resolve_manifest(read_manifest(path), tmp_path / "out", Defaults())
    reasons = {f.id: f.reason for f in items if isinstance(f, RowFailure)}
    assert "column 'head'" in reasons["a"] and "missing.npz" in reasons["a"]
