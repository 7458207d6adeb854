"""Batch stimuli for perception experiments: one manifest in, hundreds of matched clips out.

Reproducible (same manifest and seeds, same bytes), resumable (a rerun makes only
what is missing or changed), parallel on local cores or a Dask cluster.

Modules
-------
manifest     reading CSV / JSON Lines manifests
config       resolving rows into hashed item configurations
layout       output paths, id safety, locking
audio        WAV reading and writing
noise        white, speech-shaped and file noise; mixing at an SNR
tts_cache    the built-in TTS, each text made once per worker
encoding     video encoder settings that give the same bytes on any machine
item         making one stimulus
record       the per-item record beside the outputs; up-to-date checks
results      results.csv / results.json
lists        counterbalanced presentation orders (Williams designs)
executors    serial, local process pool, Dask
run          the whole batch

The names below are imported on first use, so that importing a submodule stays
cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "COLUMNS": "manifest", "Manifest": "manifest", "ManifestRow": "manifest",
    "read_manifest": "manifest",
    "Defaults": "config", "ItemConfig": "config", "RowFailure": "config",
    "SpeechSource": "config", "resolve_manifest": "config",
    "make_noise": "noise", "measure_snr": "noise", "mix_at_snr": "noise",
    "ItemRecord": "record", "up_to_date": "record",
    "presentation_lists": "lists", "williams_design": "lists",
    "BatchReport": "run", "default_jobs": "run", "run_batch": "run",
    "make_item": "item",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'festvis.batch' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value
