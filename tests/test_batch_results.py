"""The results manifest and the per-item records, without rendering."""

from __future__ import annotations

import csv
import json

from festvis.batch.config import resolve_manifest
from festvis.batch.manifest import read_manifest
from festvis.batch.record import FileEntry, ItemRecord, up_to_date, write_record
from festvis.batch.results import Outcome, write_results


def _setup(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("id,input,status,group\nok,Hallo,keep,1\nbad,Hallo,,2\n", encoding="utf-8")
    manifest = read_manifest(path)
    outdir = tmp_path / "out"
    ok, bad = resolve_manifest(manifest, outdir)
    return manifest, outdir, ok, bad


def _record(outdir, config):
    outdir.mkdir(exist_ok=True)
    video = outdir / f"{config.id}.mp4"
    video.write_bytes(b"video bytes")
    return ItemRecord(id=config.id, config_hash=config.config_hash, params=config.params(),
                      files={"video": FileEntry.of(outdir, video)}, frames=3, fps=25.0,
                      video_duration_s=0.12, audio_duration_s=None, sample_rate=None,
                      segments_duration_s=0.1, speech_gain=None, snr_db_measured=None,
                      festvis_version=config.version)


def test_results_keep_pass_through_columns_and_failures(tmp_path):
    manifest, outdir, ok, bad = _setup(tmp_path)
    record = _record(outdir, ok)
    outcomes = [Outcome(id="ok", line=2, status="made", record=record, extra=ok.extra),
                Outcome(id="bad", line=3, status="failed", reason="it broke", extra=bad.extra)]
    csv_path, json_path = write_results(outdir, outcomes, manifest)
    rows = list(csv.DictReader(csv_path.open(encoding="utf-8")))
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[0]["manifest_status"] == "keep" and rows[0]["group"] == "1"
    assert rows[1]["error"] == "it broke" and rows[1]["video"] == ""
    assert rows[0]["video_sha256"] == record.files["video"].sha256
    data = json.loads(json_path.read_text(encoding="utf-8"))
    assert data["counts"] == {"ok": 1, "failed": 1}
    assert data["manifest"] == {"file": "m.csv", "sha256": manifest.sha256}
    # a made item and an up-to-date one give the same bytes: nothing run-specific is written
    before = csv_path.read_bytes(), json_path.read_bytes()
    outcomes[0] = Outcome(id="ok", line=2, status="up-to-date", record=record, extra=ok.extra)
    write_results(outdir, outcomes, manifest)
    assert (csv_path.read_bytes(), json_path.read_bytes()) == before


def test_up_to_date_checks_hash_and_every_file(tmp_path):
    _, outdir, ok, _ = _setup(tmp_path)
    assert up_to_date(outdir, ok) is None  # nothing yet
    write_record(outdir, _record(outdir, ok))
    assert up_to_date(outdir, ok) is not None
    (outdir / "ok.mp4").write_bytes(b"video bytez")  # same size, other content
    assert up_to_date(outdir, ok) is None
    (outdir / "ok.mp4").write_bytes(b"video bytes")
    assert up_to_date(outdir, ok) is not None
    (outdir / "ok.item.json").write_text("{broken", encoding="utf-8")
    assert up_to_date(outdir, ok) is None
