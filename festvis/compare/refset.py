"""Sets of reference utterances: phone segmentations paired with reference trajectories.

``festvis fit`` and ``festvis compare`` take reference data as pairs of files
with the same name stem in the same directory:

- the segmentation, in any format festvis reads (``NAME.lab``, ``NAME.TextGrid``,
  ``NAME.pho``, ``NAME.segs`` ...), and
- the reference trajectory, a CSV of parameters and/or measures over time
  (``NAME.csv``; see :mod:`festvis.compare.reference`) on the segmentation's
  time axis.

Each argument may be a directory (every CSV in it with its segmentation
partner), a segmentation file (its ``.csv`` partner beside it) or a reference
CSV (its one segmentation partner beside it).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, UsageError

REFERENCE_SUFFIX = ".csv"
#: Files that are never segmentations (sidecars of reports, audio, params).
_NOT_SEGMENTATIONS = {".csv", ".wav", ".mp4", ".toml", ".json", ".md", ".txt", ".html", ".png",
                      ".svg", ".npz", ".flac", ".mp3", ".ogg"}


@dataclass(frozen=True)
class ReferencePair:
    """One reference utterance: a name, its segmentation file and its reference CSV."""

    name: str
    segmentation: Path
    reference: Path


def _partner_segmentation(csv_path: Path) -> Path:
    stem = csv_path.name[: -len(REFERENCE_SUFFIX)]
    cands = sorted(p for p in csv_path.parent.iterdir()
                   if p.is_file() and p != csv_path and p.name.startswith(stem + ".")
                   and p.name[len(stem):].count(".") == 1
                   and p.suffix.lower() not in _NOT_SEGMENTATIONS)
    if not cands:
        raise InputError(f"no segmentation file {stem}.* beside this reference", file=csv_path)
    if len(cands) > 1:
        raise InputError("more than one segmentation file for this reference: "
                         + ", ".join(p.name for p in cands), file=csv_path)
    return cands[0]


def find_pairs(paths: Iterable[str | os.PathLike[str]]) -> list[ReferencePair]:
    """Expand the arguments into reference pairs, sorted by name.

    Raises
    ------
    InputError
        For a path that does not exist, a reference without a segmentation or a
        segmentation without a reference, or a directory without references.
    UsageError
        When two pairs have the same name (they would be indistinguishable in reports).
    """
    pairs: list[ReferencePair] = []
    for arg in paths:
        p = Path(arg)
        if p.is_dir():
            csvs = sorted(c for c in p.iterdir()
                          if c.is_file() and c.name.endswith(REFERENCE_SUFFIX))
            if not csvs:
                raise InputError(f"no reference files (*{REFERENCE_SUFFIX}) in this directory",
                                 file=p)
            for c in csvs:
                pairs.append(ReferencePair(c.name[: -len(REFERENCE_SUFFIX)],
                                           _partner_segmentation(c), c))
        elif p.is_file():
            if p.name.endswith(REFERENCE_SUFFIX):
                pairs.append(ReferencePair(p.name[: -len(REFERENCE_SUFFIX)],
                                           _partner_segmentation(p), p))
            else:
                ref = p.with_name(p.stem + REFERENCE_SUFFIX)
                if not ref.is_file():
                    raise InputError(f"no reference trajectory {ref.name} beside this "
                                     "segmentation", file=p)
                pairs.append(ReferencePair(p.stem, p, ref))
        else:
            raise InputError("no such file or directory", file=p)
    pairs.sort(key=lambda r: (r.name, str(r.reference)))
    seen: dict[str, Path] = {}
    unique = []
    for r in pairs:
        if r.name in seen:
            if seen[r.name] == r.reference:
                continue
            raise UsageError(f"two reference utterances are named {r.name!r}: "
                             f"{seen[r.name]} and {r.reference}")
        seen[r.name] = r.reference
        unique.append(r)
    return unique
