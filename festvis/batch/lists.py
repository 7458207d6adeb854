"""Counterbalanced presentation orders for a perception experiment.

The stimuli are grouped into *cells*: condition (``av``, ``v``, ``a``), noise and
SNR, congruent or incongruent audio (``audio_from``). Each presentation list runs
through the cells in blocks; the order of the blocks follows the rows of a
Williams design (a Latin square balanced for first-order carry-over: every cell
precedes every other cell equally often across the rows; for an odd number of cells
the design has two mirrored squares), cycled if more lists are asked for than the
design has rows. Which cell gets which position in the design, and the order of the
items within each block, are drawn from a seeded generator, so the same seed gives
the same lists.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .layout import write_text_if_changed


def williams_design(n: int) -> list[list[int]]:
    """Rows of a Williams design for ``n`` treatments (``n`` rows if even, ``2n`` if odd).

    Every row is a permutation of ``range(n)``; each column holds every treatment
    equally often; each ordered pair ``(a, b)`` of different treatments stands next to
    each other (``a`` directly before ``b``) equally often over all rows.
    """
    if n < 1:
        raise ValueError("a design needs at least one treatment")
    first = [0]
    low, high = 1, n - 1
    take_low = True
    while len(first) < n:
        if take_low:
            first.append(low)
            low += 1
        else:
            first.append(high)
            high -= 1
        take_low = not take_low
    rows = [[(t + i) % n for t in first] for i in range(n)]
    if n % 2 and n > 1:
        rows += [list(reversed(r)) for r in rows]
    return rows


def cell_of(params: dict[str, Any]) -> str:
    """The design cell of an item from its resolved parameters.

    ``"av"``, ``"a"``, ``"v"``, with ``"+NOISE@SNRdB"`` when noise is added and
    ``"+incongruent"`` when the audio comes from another row.
    """
    label = params["condition"]
    if params.get("noise", "none") != "none":
        noise = params["noise"] if params["noise"] != "file" else "file"
        label += f"+{noise}@{params['snr_db']:g}dB"
    if params.get("audio_from") and params["audio_from"] != params["id"]:
        label += "+incongruent"
    return label


@dataclass(frozen=True)
class ListEntry:
    """One stimulus at one position of a presentation list."""

    position: int
    block: int
    cell: str
    id: str
    video: str
    wav: str


def presentation_lists(items: list[dict[str, Any]], k: int, seed: int) -> list[list[ListEntry]]:
    """Make ``k`` counterbalanced presentation orders over ``items``.

    Parameters
    ----------
    items
        In manifest order, each with ``id``, ``cell``, ``video`` and ``wav`` (file
        names, ``""`` where absent).
    k
        Number of lists (>= 1).
    seed
        Seed for assigning cells to design positions and for the order within blocks.

    Returns
    -------
    list of list of ListEntry
        ``k`` lists, each holding every item once.
    """
    if k < 1:
        raise ValueError("k must be at least 1")
    cells: list[str] = []
    for item in items:
        if item["cell"] not in cells:
            cells.append(item["cell"])
    if not cells:
        return [[] for _ in range(k)]
    design = williams_design(len(cells))
    rng = np.random.default_rng(seed)
    assignment = [cells[i] for i in rng.permutation(len(cells))]
    members = {c: [it for it in items if it["cell"] == c] for c in cells}
    lists = []
    for j in range(k):
        order = design[j % len(design)]
        list_rng = np.random.default_rng([seed, j])
        entries: list[ListEntry] = []
        for block, treatment in enumerate(order, start=1):
            cell = assignment[treatment]
            block_items = members[cell]
            for index in list_rng.permutation(len(block_items)):
                it = block_items[index]
                entries.append(ListEntry(position=len(entries) + 1, block=block, cell=cell,
                                         id=it["id"], video=it["video"], wav=it["wav"]))
        lists.append(entries)
    return lists


def write_lists(directory: Path, lists: list[list[ListEntry]], seed: int) -> list[Path]:
    """Write ``list_01.csv`` ... and ``lists.json`` into ``directory``; return the CSV paths."""
    width = max(2, len(str(len(lists))))
    paths = []
    for j, entries in enumerate(lists, start=1):
        buffer = io.StringIO(newline="")
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["position", "block", "cell", "id", "video", "wav"])
        for e in entries:
            writer.writerow([e.position, e.block, e.cell, e.id, e.video, e.wav])
        path = directory / f"list_{j:0{width}d}.csv"
        write_text_if_changed(path, buffer.getvalue())
        paths.append(path)
    summary = {
        "design": "Williams (blocks of cells; seeded order within blocks)",
        "seed": seed,
        "lists": [[e.id for e in entries] for entries in lists],
        "blocks": [sorted({(e.block, e.cell) for e in entries}) for entries in lists],
    }
    write_text_if_changed(directory / "lists.json", json.dumps(summary, indent=2) + "\n")
    return paths
