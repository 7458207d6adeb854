"""Batch rows whose ``.pho`` is voiced by MBROLA (``tts`` = ``mbrola:de1`` or a voice path)."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
from conftest import require_tool
from scipy.io import wavfile

from festvis.cli import main
from festvis.render.probe import probe, read_audio_track
from festvis.tts import mbrola

DATA = Path(__file__).parent / "data"
HEADER = ("id", "input", "tts", "size", "fps", "audio")


def _manifest(folder: Path, rows) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("mama.pho", "lampe.pho"):
        shutil.copy(DATA / name, folder / name)
    path = folder / "stimuli.csv"
    with path.open("w", newline="", encoding="utf-8") as handle:
        w = csv.writer(handle)
        w.writerow(HEADER)
        w.writerows(rows)
    return path


def _voice_file() -> Path:
    return mbrola.find_voice("de1")


def test_pho_rows_voiced_by_mbrola(tmp_path):
    require_tool("mbrola", "batch rows with tts = mbrola:de1 run MBROLA")
    voice = _voice_file()
    manifest = _manifest(tmp_path / "in", [
        ("mama", "mama.pho", "mbrola:de1", "96x72", "10", ""),
        ("lampe", "lampe.pho", f"mbrola:{voice}", "96x72", "10", ""),
    ])
    out = tmp_path / "out"
    assert main(["-q", "batch", str(manifest), "-o", str(out), "--jobs", "1"]) == 0
    for item, pho in (("mama", "mama.pho"), ("lampe", "lampe.pho")):
        expect = mbrola.synthesize(DATA / pho, "de1", tmp_path / f"{item}_expect.wav")
        rate, want = wavfile.read(expect)
        # the item's WAV is MBROLA's wave, sample for sample
        got_rate, got = wavfile.read(out / f"{item}.wav")
        assert got_rate == rate == 16000
        assert np.array_equal(got[:len(want)], want)
        assert not np.any(got[len(want):])  # any padding is silence
        # and the MP4's sound track is that wave (AAC is lossy: correlation, not bytes)
        video = out / f"{item}.mp4"
        assert [s.kind for s in probe(video).streams] == ["video", "audio"]
        track = read_audio_track(video)
        ref = want.astype(float) / 32768.0
        n = min(len(track), len(ref))
        lag = _best_lag(track[:n], ref[:n])
        a, b = track[lag:n], ref[:n - lag]
        corr = float(np.dot(a, b) / np.sqrt(np.dot(a, a) * np.dot(b, b)))
        assert corr > 0.95, (item, corr, lag)
    # the record names the voice, and its hash is part of the configuration
    record = json.loads((out / "mama.item.json").read_text())
    assert "mbrola:de1" in json.dumps(record)
    assert "voice_sha256" in json.dumps(record)


def _best_lag(track: np.ndarray, ref: np.ndarray, max_lag: int = 2048) -> int:
    """Samples by which the decoded track lags the reference (AAC priming)."""
    n = len(ref)
    scores = [float(np.dot(track[k:n], ref[:n - k])) for k in range(min(max_lag, n // 2))]
    return int(np.argmax(scores))


def test_clear_errors(tmp_path, capsys, monkeypatch):
    require_tool("mbrola", "the voice errors come from festvis's MBROLA runner")
    cases = [
        (("x", "mama.pho", "mbrola:xx9", "96x72", "10", ""), "MBROLA voice 'xx9' not found"),
        (("x", "Mama", "mbrola:de1", "96x72", "10", ""), "voices an MBROLA .pho input"),
        (("x", "mama.pho", "mbrola:de1", "96x72", "10", "mama.pho"), "comes from mbrola:de1"),
        (("x", "mama.pho", "mbrola:", "96x72", "10", ""), "name the MBROLA voice"),
    ]
    for k, (row, message) in enumerate(cases):
        manifest = _manifest(tmp_path / f"in{k}", [row])
        status = main(["batch", str(manifest), "-o", str(tmp_path / f"out{k}")])
        err = capsys.readouterr().err
        # a bad cell fails its row (status 1), with the message on stderr and in the results
        assert status == 1 and message in err, (row, err)
        assert message in _results(tmp_path / f"out{k}")
        assert "Traceback" not in err
        assert not list((tmp_path / f"out{k}").glob("*.mp4"))
    # no MBROLA program: the same error as render --mbrola
    manifest = _manifest(tmp_path / "noprog", [("x", "mama.pho", "mbrola:de1", "96x72", "10",
                                                "")])
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert main(["batch", str(manifest), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "MBROLA" in err and "not found" in err, err


def test_missing_diphone_fails_the_item_with_its_line(tmp_path, capsys):
    require_tool("mbrola", "the diphone error comes from MBROLA")
    folder = tmp_path / "in"
    manifest = _manifest(folder, [("bad", "bad.pho", "mbrola:de1", "96x72", "10", "")])
    # /t/ then the glottal stop: de1 has no t-? diphone (as in guten_tag_wie_geht_es_ihnen.pho)
    (folder / "bad.pho").write_text("_ 100\nt 80\n? 50\na: 200\n_ 100\n")
    status = main(["batch", str(manifest), "-o", str(tmp_path / "out"), "--jobs", "1"])
    err = capsys.readouterr().err
    assert status != 0
    assert "has no diphone t-?" in err or "has no diphone t-?" in _results(tmp_path / "out")
    assert not (tmp_path / "out" / "bad.mp4").exists()


def _results(outdir: Path) -> str:
    return "\n".join(p.read_text(errors="replace") for p in outdir.rglob("*")
                     if p.is_file() and p.suffix in (".csv", ".json", ".txt", ".log"))

