"""Batch resume: editing any input of a finished item re-makes exactly that item.

Each item below depends on one input file that no other item reads: the recording
beside a ``.pho`` input (no ``audio`` cell), a given ``audio`` file, a noise file, a
head model, a viseme map and a shipped coarticulation table (the ``ohman`` model's,
in a copy of the data folder). After a finished batch, each file in turn gets a real
edit (its bytes change, its name does not); the rerun must re-make that item, and
only that one, with outputs that differ from the first. ``--force`` re-makes all.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from festvis.batch import Defaults, run_batch
from festvis.cli import main
from festvis.resources import asset_path, data_dir

SIZE, FPS = "64x48", "10"
PHO = "_ 50\nm 70\na: 120\nm 70\na 100\n_ 50\n"


def _voice(seconds: float, f0: float, rate: int = 16000) -> np.ndarray:
    t = np.arange(int(seconds * rate)) / rate
    return np.round(0.3 * np.sin(2 * np.pi * f0 * t) * 32767).astype(np.int16)


def _inputs(folder: Path) -> Path:
    folder.mkdir(parents=True)
    (folder / "beside.pho").write_text(PHO, encoding="utf-8")
    wavfile.write(folder / "beside.wav", 16000, _voice(0.46, 140))
    (folder / "given.pho").write_text(PHO, encoding="utf-8")  # no given.wav beside it
    wavfile.write(folder / "given_rec.wav", 16000, _voice(0.46, 120))
    rng = np.random.default_rng(1)
    wavfile.write(folder / "babble.wav", 16000, (0.1 * rng.standard_normal(8000))
                  .astype(np.float32))
    shutil.copy(asset_path("generic_head.npz"), folder / "head.npz")
    shutil.copy(data_dir("viseme_maps") / "default.toml", folder / "map.toml")
    rows = [
        ("i_beside", "beside.pho", "", "", "", "", "", ""),
        ("i_audio", "given.pho", "given_rec.wav", "", "", "", "", ""),
        ("i_noise", "Mama", "", "babble.wav", "0", "", "", ""),
        ("i_model", "Mama", "", "", "", "head.npz", "", ""),
        ("i_map", "Papa", "", "", "", "", "map.toml", ""),
        ("i_table", "Mama", "", "", "", "", "", "ohman"),
        ("i_plain", "Oma", "", "", "", "", "", ""),
    ]
    manifest = folder / "m.csv"
    lines = ["id,input,audio,noise,snr_db,head,viseme_map,coarticulation,size,fps"]
    lines += [",".join([*row, SIZE, FPS]) for row in rows]
    manifest.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return manifest


def _edit_wav(path: Path) -> None:
    rate, data = wavfile.read(path)
    wavfile.write(path, rate, (data * 0.5).astype(data.dtype))


def _edit_noise(path: Path) -> None:
    # louder noise would change nothing at a fixed SNR: other noise samples
    rate, data = wavfile.read(path)
    wavfile.write(path, rate, data[::-1].copy())


def _edit_model(path: Path) -> None:
    with np.load(path, allow_pickle=False) as npz:
        arrays = {name: npz[name] for name in npz.files}
    arrays["viseme_alpha"] = arrays["viseme_alpha"] * 1.5
    np.savez(path, **arrays)


def _edit_map(path: Path) -> None:
    # the paper's map instead of the default one: other visemes for the same phones
    path.write_bytes((data_dir("viseme_maps") / "paper.toml").read_bytes())


def _edit_table(path: Path) -> None:
    # the bilabials' gesture weight to zero: the lips no longer close for the m of Mama
    text = path.read_text(encoding="utf-8")
    edited = text.replace("[gesture.bilabial]\nw = [1.0, 1.0, 1.0, 1.0, 0.8, 0.3]",
                          "[gesture.bilabial]\nw = 0.0")
    assert edited != text
    path.write_text(edited, encoding="utf-8")


def _statuses(report) -> dict[str, str]:
    return {o.id: o.status for o in report.outcomes}


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def data_copy(tmp_path, monkeypatch):
    """A private copy of the shipped data folders, used by the resolver and the models."""
    import festvis.coarticulation._params as params_module
    import festvis.resources as resources

    root = tmp_path / "data"
    for kind in ("lexicon", "viseme_maps"):
        shutil.copytree(data_dir(kind), root / kind)

    def copied(kind: str) -> Path:
        return root / kind

    monkeypatch.setattr(resources, "data_dir", copied)
    monkeypatch.setattr(params_module, "data_dir", copied)
    return root


def test_editing_each_input_remakes_exactly_its_item(tmp_path, data_copy):
    folder = tmp_path / "in"
    manifest = _inputs(folder)
    outdir = tmp_path / "out"
    defaults = Defaults(size=(64, 48), fps=10.0)

    def run():
        report = run_batch(manifest, outdir, jobs=1, quiet=True, defaults=defaults)
        assert not report.failed, [o.reason for o in report.failed]
        return _statuses(report)

    assert set(run().values()) == {"made"}
    assert set(run().values()) == {"up-to-date"}
    edits = [
        ("i_beside", folder / "beside.wav", _edit_wav),
        ("i_audio", folder / "given_rec.wav", _edit_wav),
        ("i_noise", folder / "babble.wav", _edit_noise),
        ("i_model", folder / "head.npz", _edit_model),
        ("i_map", folder / "map.toml", _edit_map),
        ("i_table", data_copy / "viseme_maps" / "coarticulation" / "ohman.toml", _edit_table),
    ]
    for item_id, path, edit in edits:
        before = {p.name: _digest(p) for p in outdir.glob(f"{item_id}.*")}
        edit(path)
        statuses = run()
        assert statuses.pop(item_id) == "made", f"editing {path.name} did not re-make {item_id}"
        assert set(statuses.values()) == {"up-to-date"}, (path.name, statuses)
        after = {p.name: _digest(p) for p in outdir.glob(f"{item_id}.*")}
        # the edit reaches the outputs: the soundtrack for audio and noise, the video
        # (face) for the model, the map and the table
        changed = "wav" if item_id in ("i_beside", "i_audio", "i_noise") else "mp4"
        assert after[f"{item_id}.{changed}"] != before[f"{item_id}.{changed}"], path.name


def test_audio_beside_the_input_is_in_the_record(tmp_path, data_copy):
    manifest = _inputs(tmp_path / "in")
    outdir = tmp_path / "out"
    report = run_batch(manifest, outdir, jobs=1, quiet=True,
                       defaults=Defaults(size=(64, 48), fps=10.0))
    beside = next(o for o in report.outcomes if o.id == "i_beside").record.params["video"]
    assert beside["audio_beside"] == "beside.wav"
    assert beside["audio_sha256"] == _digest(tmp_path / "in" / "beside.wav")
    assert "audio" not in beside  # no absolute path, no cell that was not written


def test_force_remakes_every_item(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    manifest = folder / "m.csv"
    manifest.write_text(f"id,input,size,fps\na,Mama,{SIZE},{FPS}\nb,Oma,{SIZE},{FPS}\n",
                        encoding="utf-8")
    outdir = tmp_path / "out"
    assert main(["--quiet", "batch", str(manifest), "-o", str(outdir), "--jobs", "1"]) == 0
    first = {p.name: (p.stat().st_mtime_ns, _digest(p)) for p in outdir.glob("*.mp4")}
    for path in outdir.glob("*.mp4"):  # so that a re-made file shows a new mtime
        os.utime(path, ns=(0, 0))
    capsys.readouterr()
    assert main(["batch", str(manifest), "-o", str(outdir), "--jobs", "1", "--force"]) == 0
    assert "2 items: 2 made, 0 up to date, 0 failed" in capsys.readouterr().err
    for path in outdir.glob("*.mp4"):
        assert path.stat().st_mtime_ns != 0  # written again
        assert _digest(path) == first[path.name][1]  # and to the same bytes
    capsys.readouterr()
    assert main(["batch", str(manifest), "-o", str(outdir), "--jobs", "1"]) == 0
    assert "2 items: 0 made, 2 up to date, 0 failed" in capsys.readouterr().err
