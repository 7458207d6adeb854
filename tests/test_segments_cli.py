"""`festvis segments`: output formats, options, and exit status 2 with one line on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from festvis.cli import main
from tests.conftest import REALDATA, require_tool
from tests.test_readers_real import EXPECTED_FAILURES, real_files

PHO = REALDATA / "pho" / "mbrolav_de1_demo.pho"
UTF16 = REALDATA / "textgrid" / "praat_utf16be_ipa_long.TextGrid"


def run_cli(*args, stdin: bytes | None = None):
    return subprocess.run([sys.executable, "-m", "festvis", *map(str, args)], input=stdin,
                          capture_output=True, timeout=60)


def test_table(capsys):
    assert main(["segments", str(PHO)]) == 0
    out = capsys.readouterr().out
    assert "# format: pho" in out and "# phone set: mbrola_de" in out
    assert "# note: phone set detected: mbrola_de" in out
    rows = [ln for ln in out.splitlines() if not ln.startswith("#") and ln.strip()][1:]
    assert len(rows) == 46
    assert rows[0].split()[:6] == ["1", "0.0000", "0.0500", "50.0", "_", "_"]


def test_tsv(capsys):
    assert main(["segments", str(UTF16), "--output-format", "tsv"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0].split("\t") == ["segment", "start", "end", "duration", "label",
                                    "phone", "line", "pitch"]
    assert lines[1].split("\t")[0] == "1"
    assert [ln.split("\t")[5] for ln in lines[1:]] == ["_", "g", "u:", "t", "@", "n", "t",
                                                       "a:", "k", "_"]
    assert "note: phone set detected: mfa_de_ipa" in captured.err


def test_json(capsys):
    assert main(["segments", str(REALDATA / "festival/merlin_testutt_001.utt"),
                 "--output-format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["format"] == "est-utt" and data["phoneset"] == "radio"
    assert data["segments"][1] == {"label": "ao", "phone": "O", "start": 0.22,
                                   "end": 0.32503, "line": 28, "pitch": []}
    assert [w["text"] for w in data["words"]][:2] == ["All", "mimsy"]


def test_format_tier_phoneset_options(capsys):
    path = REALDATA / "textgrid/emuwebapp_K67MR003.TextGrid"
    assert main(["segments", str(path), "--format", "textgrid", "--tier", "MAU",
                 "--phoneset", "webmaus_sampa", "--output-format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["phoneset"] == "webmaus_sampa"
    assert not any("detected" in n for n in data["notes"])


def test_unknown_warn_splits_a_cluster_label(capsys):
    # "ripped": the ELAN-made phone tier writes the cluster /pt/ as one label "PT"
    path = REALDATA / "textgrid/praatio_bobby_phones_elan.TextGrid"
    assert main(["segments", str(path), "--unknown", "warn", "--output-format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert "unknown phone 'PT' read as the sequence 'p t', its time shared evenly" in data["notes"]
    pt = [s for s in data["segments"] if s["label"] == "PT"]
    assert [s["phone"] for s in pt] == ["p", "t"]
    assert pt[0]["end"] == pytest.approx(pt[1]["start"])


def test_stdin_sniffed():
    res = run_cli("segments", "-", "--output-format", "tsv", stdin=UTF16.read_bytes())
    assert res.returncode == 0, res.stderr
    assert res.stdout.decode().count("\n") == 11


@pytest.mark.parametrize("args, stdin, fragment", [
    (["segments", str(REALDATA / "textgrid/praatio_bobby_phones_elan.TextGrid")], None,
     "praatio_bobby_phones_elan.TextGrid:44: unknown phone 'PT'"),
    (["segments", "/nonexistent/file.pho"], None, "/nonexistent/file.pho: no such file"),
    (["segments", "-"], b"#\n0.5 1 a\n0.2 1 b\n", "<stdin>:3: time not increasing"),
    (["segments", "-"], b"\x00\x01\x02binary\xff" * 20, "not a text file"),
    (["segments", "-"], b"", "<stdin>: the file is empty"),
    (["segments", str(PHO), "--phoneset", "klingon"], None, "no lexicon named 'klingon'"),
    (["segments", str(PHO), "--format", "wav"], None, "unknown format 'wav'"),
    (["segments", str(PHO), "--tier", "phones"], None, "--tier applies to TextGrids only"),
])
def test_bad_input_exit_2_one_line(args, stdin, fragment):
    res = run_cli(*args, stdin=stdin)
    err = res.stderr.decode()
    assert res.returncode == 2, err
    assert res.stdout == b""
    assert err.count("\n") == 1 and err.startswith("festvis: error: ")
    assert fragment in err
    assert "Traceback" not in err


def test_praat_written_utf16_textgrid(tmp_path):
    """A TextGrid with IPA labels saved by real Praat (UTF-16 with BOM) reads back."""
    praat = require_tool("praat_nogui", "writes the UTF-16 TextGrid")
    out = tmp_path / "praat.TextGrid"
    script = tmp_path / "make.praat"
    script.write_text(
        'Create TextGrid: 0, 0.6, "words phones", ""\n'
        'Insert boundary: 2, 0.1\nInsert boundary: 2, 0.25\nInsert boundary: 2, 0.45\n'
        'Set interval text: 2, 2, "ʃ"\nSet interval text: 2, 3, "ɔʏ"\n'
        'Set interval text: 2, 4, "ç"\n'
        'Insert boundary: 1, 0.1\nSet interval text: 1, 2, "scheuch"\n'
        f'Save as text file: "{out}"\n', encoding="utf-8")
    res = subprocess.run([praat, "--run", str(script)], capture_output=True, timeout=60)
    assert res.returncode == 0, res.stderr.decode()
    assert out.read_bytes()[:2] in (b"\xfe\xff", b"\xff\xfe")  # Praat chose UTF-16
    from festvis.phonesets import canonicalize
    from festvis.readers import read

    utt = canonicalize(read(out))
    assert utt.labels() == ["", "ʃ", "ɔʏ", "ç"]
    assert utt.phones() == ["_", "S", "OY", "C"]
    assert utt.segments[-1].end == pytest.approx(0.6)
    assert [w.text for w in utt.words] == ["scheuch"]


@pytest.mark.parametrize("name", real_files())
def test_segments_on_every_real_file(name, capsys):
    """The inspection command on each real file: a table, or exit 2 with one line."""
    status = main(["segments", str(REALDATA / name)])
    captured = capsys.readouterr()
    if name in EXPECTED_FAILURES:
        assert status == 2 and captured.out == ""
        assert captured.err.count("\n") == 1
        assert captured.err.startswith(f"festvis: error: {REALDATA / name}")
    else:
        assert status == 0, captured.err
        assert captured.out.startswith(f"# source: {REALDATA / name}\n# format: ")
