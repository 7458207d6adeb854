"""The record beside each item's outputs: what made them, and their fingerprints.

``OUTDIR/ID.item.json`` is written after the item's files are in place, so its
presence marks a complete item. A rerun compares its configuration hash with the
row's and the SHA-256 of every file it lists with the file on disk; only if all
match is the item up to date (a file edited, truncated or deleted by hand makes it
stale, and it is made again).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..fileio import write_text_atomic
from .config import ItemConfig, sha256_file
from .layout import record_path, relative_name


@dataclass(frozen=True)
class FileEntry:
    """One output file: its name relative to OUTDIR, size in bytes and SHA-256 (hex)."""

    name: str
    bytes: int
    sha256: str

    @classmethod
    def of(cls, outdir: Path, path: Path) -> FileEntry:
        """Fingerprint ``path`` (inside ``outdir``)."""
        return cls(name=relative_name(outdir, path), bytes=path.stat().st_size,
                   sha256=sha256_file(path))


@dataclass
class ItemRecord:
    """What one item's outputs are and what made them.

    Attributes
    ----------
    id, config_hash, params
        The item, the hash of its configuration and the resolved parameters.
    files
        Role (``"video"``, ``"wav"``) -> :class:`FileEntry`.
    frames
        Number of video frames.
    fps
        Frame rate of the video in frames/s.
    video_duration_s
        ``frames / fps`` in seconds.
    audio_duration_s, sample_rate
        Length in seconds and rate in Hz of the soundtrack (``None`` for a silent video).
    segments_duration_s
        End of the last segment of the utterance driving the face, in seconds.
    speech_gain
        Factor applied to the speech (below 1 only when noise would have clipped).
    snr_db_measured
        SNR of the written WAV measured against the speech part, in dB.
    festvis_version
        Version that made the outputs.
    notes
        Things worth knowing (audio padded, phones mapped ...).
    """

    id: str
    config_hash: str
    params: dict[str, Any]
    files: dict[str, FileEntry]
    frames: int
    fps: float
    video_duration_s: float
    audio_duration_s: float | None
    sample_rate: int | None
    segments_duration_s: float
    speech_gain: float | None
    snr_db_measured: float | None
    festvis_version: str
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ItemRecord:
        """Inverse of :meth:`to_dict`."""
        data = dict(data)
        data["files"] = {k: FileEntry(**v) for k, v in data["files"].items()}
        return cls(**data)


def write_record(outdir: Path, record: ItemRecord) -> Path:
    """Write ``OUTDIR/ID.item.json`` atomically (sorted keys, so identical records are
    identical bytes)."""
    path = record_path(outdir, record.id)
    write_text_atomic(path, json.dumps(record.to_dict(), indent=2, sort_keys=True) + "\n")
    return path


def read_record(outdir: Path, item_id: str) -> ItemRecord | None:
    """The stored record of ``item_id``, or ``None`` if absent or unreadable."""
    path = record_path(outdir, item_id)
    try:
        return ItemRecord.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, TypeError, KeyError):
        return None


def up_to_date(outdir: Path, config: ItemConfig) -> ItemRecord | None:
    """The item's record if its outputs exist and match ``config``, else ``None``.

    Matching means: the record's configuration hash equals ``config.config_hash``
    and every file it lists exists with the recorded size and SHA-256.
    """
    record = read_record(outdir, config.id)
    if record is None or record.config_hash != config.config_hash:
        return None
    for entry in record.files.values():
        path = outdir / entry.name
        try:
            if path.stat().st_size != entry.bytes or sha256_file(path) != entry.sha256:
                return None
        except OSError:
            return None
    return record
