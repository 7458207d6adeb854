"""The results manifest of a batch: ``results.csv`` and ``results.json`` in OUTDIR.

One entry per manifest row, in manifest order: ``ok`` with its files (names
relative to OUTDIR, sizes, SHA-256), frame count, durations, the resolved
parameters and the festvis version; or ``failed`` with the reason. Nothing in it
depends on the run (no timings, no absolute output paths, no "skipped" flags), so a
batch that was interrupted and resumed writes the same bytes as one that ran
through.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from .config import RowFailure
from .layout import RESULTS_CSV, RESULTS_JSON, write_text_if_changed
from .lists import cell_of
from .manifest import Manifest
from .record import ItemRecord


@dataclass(frozen=True)
class Outcome:
    """What became of one row: a record (``ok``) or a failure, and whether it was made now.

    Attributes
    ----------
    id, line
        The row.
    status
        ``"made"``, ``"up-to-date"`` or ``"failed"``.
    record
        The item's record, for the first two.
    reason
        Why it failed.
    extra
        Pass-through columns.
    """

    id: str
    line: int
    status: str
    record: ItemRecord | None = None
    reason: str | None = None
    extra: dict[str, str] | None = None

    @property
    def ok(self) -> bool:
        """True unless the row failed."""
        return self.status != "failed"

    @classmethod
    def failed(cls, failure: RowFailure) -> Outcome:
        """An outcome for a row failure."""
        return cls(id=failure.id, line=failure.line, status="failed", reason=failure.reason,
                   extra=failure.extra)


CSV_COLUMNS = (
    "id", "status", "error", "line", "condition", "cell", "video", "video_bytes",
    "video_sha256", "wav", "wav_bytes", "wav_sha256", "frames", "fps", "video_duration_s",
    "audio_duration_s", "segments_duration_s", "sample_rate", "width", "height", "view",
    "model", "model_sha256", "coarticulation", "viseme_map", "input", "input_sha256", "tts",
    "audio", "audio_from", "noise", "noise_file", "snr_db", "snr_db_measured", "speech_gain",
    "seed", "backend", "config_hash", "festvis_version",
)


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6f}".rstrip("0").rstrip(".") if value == value else "nan"
    return str(value)


def csv_row(outcome: Outcome) -> dict[str, str]:
    """The flat results-CSV row of an outcome (festvis columns only)."""
    row = dict.fromkeys(CSV_COLUMNS, "")
    row.update(id=outcome.id, line=str(outcome.line))
    if not outcome.ok or outcome.record is None:
        row.update(status="failed", error=outcome.reason or "")
        return row
    rec = outcome.record
    p = rec.params
    video, wav = rec.files.get("video"), rec.files.get("wav")
    source = p["video"]
    audio = p["audio"] or {}
    row.update(
        status="ok", condition=p["condition"], cell=cell_of(p),
        video=video.name if video else "", video_bytes=_fmt(video.bytes if video else None),
        video_sha256=video.sha256 if video else "",
        wav=wav.name if wav else "", wav_bytes=_fmt(wav.bytes if wav else None),
        wav_sha256=wav.sha256 if wav else "",
        frames=_fmt(rec.frames), fps=_fmt(rec.fps), video_duration_s=_fmt(rec.video_duration_s),
        audio_duration_s=_fmt(rec.audio_duration_s),
        segments_duration_s=_fmt(rec.segments_duration_s), sample_rate=_fmt(rec.sample_rate),
        width=_fmt(p["size"][0]), height=_fmt(p["size"][1]), view=p["view"],
        model=p["model"] or "(bundled)", model_sha256=p["model_sha256"] or "",
        coarticulation=p["coarticulation"], viseme_map=p["viseme_map"],
        input=source.get("file") or source.get("text", ""),
        input_sha256=source.get("file_sha256") or "", tts=source.get("tts") or "",
        audio=audio.get("audio") or "", audio_from=p["audio_from"] or "",
        noise=p["noise"], noise_file=p["noise_file"] or "", snr_db=_fmt(p["snr_db"]),
        snr_db_measured=_fmt(rec.snr_db_measured), speech_gain=_fmt(rec.speech_gain),
        seed=_fmt(p["seed"]), backend=p["backend"], config_hash=rec.config_hash,
        festvis_version=rec.festvis_version,
    )
    return row


def write_results(outdir: Path, outcomes: list[Outcome], manifest: Manifest) -> tuple[Path, Path]:
    """Write ``results.csv`` and ``results.json`` atomically; return their paths.

    Parameters
    ----------
    outdir
        The batch's output directory.
    outcomes
        One per manifest row, in manifest order.
    manifest
        The manifest (its file name and SHA-256 go into the JSON; its pass-through
        columns are appended to the CSV after the festvis columns, as
        ``manifest_NAME`` where NAME is also a results column).
    """
    # pass-through columns keep their names, unless one is also a results column
    extras = {c: c if c not in CSV_COLUMNS else f"manifest_{c}" for c in manifest.extra_columns}
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=[*CSV_COLUMNS, *extras.values()],
                            lineterminator="\n")
    writer.writeheader()
    items = []
    for outcome in outcomes:
        row = csv_row(outcome)
        for column, name in extras.items():
            row[name] = (outcome.extra or {}).get(column, "")
        writer.writerow(row)
        entry: dict[str, Any] = {"id": outcome.id, "line": outcome.line,
                                 "status": "ok" if outcome.ok else "failed"}
        if outcome.ok and outcome.record is not None:
            entry.update(outcome.record.to_dict())
            entry["cell"] = cell_of(outcome.record.params)
        else:
            entry["error"] = outcome.reason
        if outcome.extra:
            entry["extra"] = outcome.extra
        items.append(entry)
    summary = {
        "festvis_version": __version__,
        "manifest": {"file": manifest.path.name, "sha256": manifest.sha256},
        "counts": {"ok": sum(o.ok for o in outcomes),
                   "failed": sum(not o.ok for o in outcomes)},
        "items": items,
    }
    csv_path, json_path = outdir / RESULTS_CSV, outdir / RESULTS_JSON
    write_text_if_changed(csv_path, buffer.getvalue())
    write_text_if_changed(json_path, json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return csv_path, json_path
