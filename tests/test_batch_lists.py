"""Counterbalanced presentation lists: Williams designs and seeded block orders."""

from __future__ import annotations

import csv
from collections import Counter

import pytest

from festvis.batch.lists import cell_of, presentation_lists, williams_design, write_lists


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 7])
def test_williams_design_is_balanced(n):
    rows = williams_design(n)
    assert len(rows) == (2 * n if n % 2 and n > 1 else n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for column in zip(*rows, strict=True):
        counts = Counter(column)
        assert len(set(counts.values())) == 1 and len(counts) == n
    pairs = Counter((r[i], r[i + 1]) for r in rows for i in range(n - 1))
    if n > 1:
        assert len(pairs) == n * (n - 1)
        assert len(set(pairs.values())) == 1


def _items():
    items = []
    for cell in ("av", "v", "a", "av+white@-5dB"):
        for k in range(3):
            items.append({"id": f"{cell}-{k}", "cell": cell, "video": f"{cell}-{k}.mp4",
                          "wav": "" if cell == "v" else f"{cell}-{k}.wav"})
    return items


def test_lists_hold_every_item_once_in_blocks():
    lists = presentation_lists(_items(), 4, seed=1)
    assert len(lists) == 4
    firsts = set()
    for entries in lists:
        assert sorted(e.id for e in entries) == sorted(i["id"] for i in _items())
        assert [e.position for e in entries] == list(range(1, 13))
        blocks = [e.cell for e in entries]
        # each cell occupies one contiguous block of its 3 items
        runs = [blocks[i] for i in range(len(blocks)) if i == 0 or blocks[i] != blocks[i - 1]]
        assert len(runs) == 4 and len(set(runs)) == 4
        firsts.add(runs[0])
    assert len(firsts) == 4  # a Latin square: each cell opens one list


def test_lists_are_seeded():
    a = presentation_lists(_items(), 3, seed=7)
    assert a == presentation_lists(_items(), 3, seed=7)
    assert a != presentation_lists(_items(), 3, seed=8)


def test_cells():
    p = {"id": "x", "condition": "av", "noise": "white", "snr_db": -5.0, "audio_from": "y"}
    assert cell_of(p) == "av+white@-5dB+incongruent"
    assert cell_of({"id": "x", "condition": "v", "noise": "none", "snr_db": None,
                    "audio_from": None}) == "v"


def test_write_lists(tmp_path):
    paths = write_lists(tmp_path, presentation_lists(_items(), 2, seed=0), seed=0)
    assert [p.name for p in paths] == ["list_01.csv", "list_02.csv"]
    rows = list(csv.DictReader(paths[0].open(encoding="utf-8")))
    assert len(rows) == 12 and set(rows[0]) == {"position", "block", "cell", "id", "video", "wav"}
    assert (tmp_path / "lists.json").is_file()
