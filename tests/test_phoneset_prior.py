"""A format's natural phone set is the prior: a stray label is an unknown phone, not a new set.

For every reader: a file of that format whose labels its prior knows is read in the
prior even where another set knows them too; one stray label that another set knows
stops with the unknown-phone error naming the label, the file and its line (and is
mapped with ``--unknown warn``, the file still read in the prior); a file written
wholly in another alphabet is read in that alphabet, and the note says why.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from festvis.errors import UnknownPhoneError
from festvis.phonesets import (
    FORMAT_PHONESETS,
    SWITCH_MARGIN,
    available_phonesets,
    canonicalize,
    choose_phoneset,
    load_phoneset,
)
from festvis.readers import FORMATS, read

DUR = 0.1  # s per segment


def _pho(labels: list[str]) -> tuple[str, list[int]]:
    lines = ["; a test file", *(f"{lab} {DUR * 1000:.0f}" for lab in labels)]
    return "\n".join(lines) + "\n", [i + 2 for i in range(len(labels))]


def _segs(labels: list[str]) -> tuple[str, list[int]]:
    lines = ["separator ;", "nfields 1", "#"]
    lines += [f"{DUR * (i + 1):.3f} 121 {lab}" for i, lab in enumerate(labels)]
    return "\n".join(lines) + "\n", [i + 4 for i in range(len(labels))]


def _htk(labels: list[str]) -> tuple[str, list[int]]:
    unit = round(DUR * 1e7)
    lines = [f"{i * unit} {(i + 1) * unit} {lab}" for i, lab in enumerate(labels)]
    return "\n".join(lines) + "\n", [i + 1 for i in range(len(labels))]


def _est(labels: list[str]) -> tuple[str, list[int]]:
    n = len(labels)
    head = ["EST_File utterance", "DataType ascii", "version 2", "EST_Header_End",
            f"Features max_id {n} ; type Text ;", "Stream_Items"]
    items = [f"{i + 1} id _{i + 1} ; name {lab} ; end {DUR * (i + 1):.3f} ;"
             for i, lab in enumerate(labels)]
    rel = ["End_of_Stream_Items", "Relations", "Relation Segment ; ()"]
    rel += [f"{i + 1} {i + 1} 0 0 {i + 2 if i + 1 < n else 0} {i}" for i in range(n)]
    rel += ["End_of_Relation", "End_of_Relations", "End_of_Utterance"]
    return "\n".join(head + items + rel) + "\n", [len(head) + i + 1 for i in range(n)]


def _textgrid(labels: list[str]) -> tuple[str, list[int]]:
    n = len(labels)
    end = DUR * n
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0",
             f"xmax = {end:g}", "tiers? <exists>", "size = 1", "item []:", "    item [1]:",
             '        class = "IntervalTier"', '        name = "MAU"', "        xmin = 0",
             f"        xmax = {end:g}", f"        intervals: size = {n}"]
    where = []
    for i, lab in enumerate(labels):
        lines += [f"        intervals [{i + 1}]:", f"            xmin = {DUR * i:g}",
                  f"            xmax = {DUR * (i + 1):g}"]
        where.append(len(lines) - 1)  # the reader names the interval's xmin line
        lines.append(f'            text = "{lab}"')
    return "\n".join(lines) + "\n", where


WRITERS: dict[str, tuple[str, Callable[[list[str]], tuple[str, list[int]]]]] = {
    "pho": (".pho", _pho),
    "festival-segs": (".segs", _segs),
    "htk": (".lab", _htk),
    "est-utt": (".utt", _est),
    "textgrid": (".TextGrid", _textgrid),
}

#: "Hallo" (or the nearest word) in each prior's own notation: every label known to it.
HALLO = {
    "mbrola_de": ["_", "h", "a", "l", "o:", "_"],
    "ims_german": ["_", "h", "a", "l", "o:", "_"],
    "webmaus_sampa": ["<p:>", "h", "a", "l", "o:", "<p:>"],
    "radio": ["pau", "hh", "aa", "l", "ow", "pau"],
}

#: Labels tried as the stray one: the first the prior lacks but another set knows.
STRAYS = ["th", "dh", "{", "AE", "ʃ", "ɹ", "@U"]


def _stray_for(prior: str) -> str:
    ps = load_phoneset(prior)
    for lab in STRAYS:
        if ps.lookup(lab) is None and any(
                load_phoneset(n).lookup(lab) is not None for n in available_phonesets()):
            return lab
    raise AssertionError(f"no stray label for {prior}")


def _write(tmp_path, fmt: str, labels: list[str]):
    suffix, writer = WRITERS[fmt]
    text, lines = writer(labels)
    path = tmp_path / f"input{suffix}"
    path.write_text(text, encoding="utf-8")
    return path, lines


def test_every_reader_has_a_prior_and_a_writer_here():
    assert set(FORMAT_PHONESETS) == set(FORMATS)
    assert set(WRITERS) == set(FORMATS)
    for fmt, sets in FORMAT_PHONESETS.items():
        for name in sets:
            load_phoneset(name)  # every named set exists
        assert sets[0] in HALLO, fmt


@pytest.mark.parametrize("fmt", FORMATS)
def test_prior_is_used_when_it_knows_every_label(tmp_path, fmt):
    prior = FORMAT_PHONESETS[fmt][0]
    path, _ = _write(tmp_path, fmt, HALLO[prior])
    utt = canonicalize(read(path))
    assert utt.format == fmt
    assert utt.phoneset == prior
    assert any(n.startswith(f"phone set detected: {prior}, the usual set") for n in utt.notes)
    assert utt.phones()[1:5] == ["h", "a:" if prior == "radio" else "a", "l", "o:"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_one_stray_label_is_an_unknown_phone_not_another_set(tmp_path, fmt):
    prior = FORMAT_PHONESETS[fmt][0]
    stray = _stray_for(prior)
    labels = [*HALLO[prior][:3], stray, *HALLO[prior][3:]]
    path, lines = _write(tmp_path, fmt, labels)
    with pytest.raises(UnknownPhoneError) as info:
        canonicalize(read(path))
    err = info.value
    assert f"{stray!r}" in str(err) and f"phone set {prior}" in str(err)
    assert err.file == str(path)
    assert err.line == lines[3]
    out = canonicalize(read(path), unknown="warn")
    assert out.phoneset == prior
    assert len(out.segments) >= len(labels)
    assert any(n.startswith(f"unknown phone {stray!r} (line {lines[3]})") for n in out.notes)


def test_pho_with_english_th_stops_at_its_line(tmp_path):
    path = tmp_path / "stuhl.pho"
    path.write_text("_ 50\nS 90\nt 60\nu: 150\nth 70\nl 80\n_ 50\n", encoding="utf-8")
    with pytest.raises(UnknownPhoneError) as info:
        canonicalize(read(path))
    assert info.value.line == 5 and "'th'" in str(info.value)
    assert "mbrola_de" in str(info.value)
    warned = canonicalize(read(path), unknown="warn")
    assert warned.phoneset == "mbrola_de"
    assert warned.phones()[:4] == ["_", "S", "t", "u:"] and len(warned.phones()) == 7
    assert any(n.startswith("unknown phone 'th' (line 5) mapped to") for n in warned.notes)


def test_a_file_in_another_alphabet_switches_and_the_note_says_why(tmp_path):
    # English MBROLA (en1-style SAMPA) in a .pho: mbrola_de lacks { and V
    path, _ = _write(tmp_path, "pho", ["_", "k", "{", "t", "s", "@U", "V", "_"])
    utt = canonicalize(read(path))
    assert utt.phoneset == "sampa_en"
    note = next(n for n in utt.notes if n.startswith("phone set detected"))
    assert "not mbrola_de, the usual set of MBROLA .pho files" in note
    assert "'{'" in note and "'V'" in note


def test_switch_needs_the_margin():
    # one label more explained by another set: the prior stays
    labels = ["_", "h", "a", "l", "o:", "{"]
    assert choose_phoneset(labels, "pho").name == "mbrola_de"
    assert SWITCH_MARGIN >= 2
    more = [*labels, "@U", "V"]
    choice = choose_phoneset(more, "pho")
    assert choice.name == "sampa_en" and "does not know" in choice.note


def test_phoneset_option_overrides_the_prior(tmp_path):
    path, _ = _write(tmp_path, "pho", ["_", "h", "a", "l", "th", "_"])
    utt = canonicalize(read(path), "webmaus_sampa")
    assert utt.phoneset == "webmaus_sampa"
    assert not any("detected" in n for n in utt.notes)


def test_format_without_prior_detects_freely():
    choice = choose_phoneset(["pau", "hh", "ay"], None)
    assert choice.name == "radio"
    assert choice.note == "phone set detected: radio (3 of 3 distinct labels known)"
