"""Every reader against the real files in realdata/ (written by real tools)."""

from __future__ import annotations

import pytest

from festvis.errors import FestvisError, InputError, UnknownPhoneError
from festvis.phonesets import canonical_phones, canonicalize
from festvis.readers import read
from tests.conftest import REALDATA

EXCLUDE_SUFFIXES = ("_license.txt", "LICENSE.md", ".md")


def real_files() -> list[str]:
    files = [p for p in sorted(REALDATA.glob("*/*"))
             if p.is_file() and p.parent.name != "phonesets"
             and not p.name.endswith(EXCLUDE_SUFFIXES)]
    return [str(p.relative_to(REALDATA)) for p in files]


#: Files that hold no usable phone segmentation, and the error each must give.
EXPECTED_FAILURES = {
    # MFA *input*: one interval holding a whole sentence, no phone tier.
    "textgrid/mfa_multilingual_ipa_short.TextGrid": (InputError, "no phone tier found"),
    # ELAN export with a word tier "default" only.
    "textgrid/readtextgrid_elan.TextGrid": (InputError, "no phone tier found"),
    # Two tiers "Mary"/"John" with one empty interval each, and a point tier.
    "textgrid/readtextgrid_short.TextGrid": (InputError, "no phone tier found"),
    # Adversarial Praat-syntax file: tiers named "! Fake Comment" etc., no phones.
    "textgrid/readtextgrid_hard-to-parse.TextGrid": (InputError, "no phone tier found"),
    # ARPAbet phone tier with a label "PT" (P and T run together by its author).
    "textgrid/praatio_bobby_phones_elan.TextGrid": (UnknownPhoneError, "'PT'"),
}

#: For files that parse: (format, phone set detected).
EXPECTED = {
    "festival/merlin_testutt_001.utt": ("est-utt", "radio"),
    "festival/speechtools_key.lab": ("festival-segs", None),
    "htk/emuwebapp_dfg91_s1em_0666.MAU": ("festival-segs", "webmaus_sampa"),
    "htk/emuwebapp_msajc012.lab": ("festival-segs", "sampa_en"),
    "htk/merlin_testutt_001_full.lab": ("htk", "radio"),
    "htk/merlin_testutt_001_mono.lab": ("htk", "radio"),
    "htk/nnmnkwii_arctic_a0009_phone.lab": ("htk", "radio"),
    "htk/nnmnkwii_p225_001.lab": ("htk", "radio"),
    "pho/mbrolav_en1_mbrola.pho": ("pho", "sampa_en"),
    "pho/mbrolav_us1_alice.pho": ("pho", "sampa_en"),
    "textgrid/emuwebapp_K67MR003.TextGrid": ("textgrid", "webmaus_sampa"),
    "textgrid/emuwebapp_ichmalemitherrndunnerer.TextGrid": ("textgrid", "webmaus_sampa"),
    "textgrid/mfa_mfa_michael.TextGrid": ("textgrid", "mfa_en_ipa"),
    "textgrid/polyglotdb_maus_test.TextGrid": ("textgrid", "arpabet"),
    "textgrid/polyglotdb_mfa_test.TextGrid": ("textgrid", "arpabet"),
    "textgrid/polyglotdb_mfa_test_phones_speaker1_speaker2_yes.TextGrid":
        ("textgrid", "arpabet"),
    "textgrid/praat_utf16be_ipa_long.TextGrid": ("textgrid", "mfa_de_ipa"),
    "textgrid/praatio_sppas_bobby.TextGrid": ("textgrid", "sampa_en"),
}


def test_corpus_is_there(realdata):
    names = real_files()
    assert len(names) >= 45
    assert not any(n.endswith("_license.txt") for n in names)


@pytest.mark.parametrize("name", real_files())
def test_real_file_parses_or_fails_clearly(name, realdata):
    path = realdata / name
    if name in EXPECTED_FAILURES:
        kind, text = EXPECTED_FAILURES[name]
        with pytest.raises(kind) as info:
            canonicalize(read(path))
        message = str(info.value)
        assert text in message
        assert str(path) in message and "\n" not in message
        return
    utt = canonicalize(read(path))
    fmt, phoneset = EXPECTED.get(name, ("pho", "mbrola_de"))
    assert utt.format == fmt
    if phoneset is not None:
        assert utt.phoneset == phoneset
    assert any(n.startswith("phone set detected") for n in utt.notes)
    assert utt.segments and utt.duration > 0
    canon = set(canonical_phones())
    for prev, seg in zip(utt.segments, utt.segments[1:], strict=False):
        assert seg.start == pytest.approx(prev.end, abs=1e-9)
    for seg in utt.segments:
        assert seg.phone in canon
        assert seg.end >= seg.start >= 0
    assert utt.segments[0].start == 0


def test_expected_tables_name_real_files():
    names = set(real_files())
    assert set(EXPECTED_FAILURES) <= names
    assert set(EXPECTED) <= names


# ---- content checks, one or more per format ---------------------------------


def test_pho_durations_and_pitch(realdata):
    utt = read(realdata / "pho/mbrolav_de1_demo.pho")
    first = utt.segments[:4]
    assert [s.label for s in first] == ["_", "h", "a", "l"]
    assert [s.duration for s in first] == pytest.approx([0.050, 0.020, 0.080, 0.120])
    assert first[0].pitch == ((25.0, 275.0),)
    assert first[2].pitch == ((1.0, 275.0), (90.0, 235.0))
    assert first[0].line == 3  # after two comment lines


def test_pho_parenthesised_pitch_de6(realdata):
    utt = read(realdata / "pho/mbrolav_de6_english.pho")
    assert utt.segments[0].label == "I"
    assert utt.segments[0].pitch == ((0.0, 110.0),)
    o = next(s for s in utt.segments if s.label == "O" and len(s.pitch) == 2)
    assert o.pitch == ((0.0, 85.0), (100.0, 105.0))


def test_pho_frequency_command_applied(realdata):
    utt = read(realdata / "pho/mbrolav_de8_traum.pho")
    assert utt.segments[0].pitch == (pytest.approx((100.0, 182.23 * 0.8)),)
    assert any("F=0.8" in n for n in utt.notes)


def test_pho_flush_line_and_blank_lines(realdata):
    utt = read(realdata / "pho/mbrolav_de5_de5test.pho")
    assert any("flush" in n for n in utt.notes)
    movies = read(realdata / "pho/mbrolav_de4_de4.movies.pho")  # blank line between phones
    assert movies.segments[1].label == "OY" and movies.segments[1].line == 3


def test_de4_glottal_prefix_splits(realdata):
    utt = canonicalize(read(realdata / "pho/mbrolav_de4_de4.movies.pho"))
    i = next(k for k, s in enumerate(utt.segments) if s.label == "?I")
    glottal, vowel = utt.segments[i], utt.segments[i + 1]
    assert (glottal.phone, vowel.phone) == ("?", "I")
    assert glottal.duration == pytest.approx(0.030)
    assert vowel.end - glottal.start == pytest.approx(0.111)
    assert vowel.pitch == ((66.0, 100.0), (100.0, 106.0)) and glottal.pitch == ()


def test_de6_effort_suffixes_stripped(realdata):
    utt = canonicalize(read(realdata / "pho/mbrolav_de6_hoerzu.pho"))
    by_label = {s.label: s.phone for s in utt.segments}
    assert by_label["u:_loud"] == "u:"
    assert by_label["ts_loud"] == "ts"
    assert by_label["?"] == "?"


def test_pho_total_duration_matches_sum(realdata):
    path = realdata / "pho/mbrolav_de2_tts.pho"
    total = 0.0
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts and not line.startswith(";"):
            total += float(parts[1])
    assert read(path).duration == pytest.approx(total / 1000)


def test_est_utterance_segments_and_words(realdata):
    utt = read(realdata / "festival/merlin_testutt_001.utt")
    assert utt.labels()[:4] == ["pau", "ao", "l", "m"]
    assert utt.segments[0].end == pytest.approx(0.22)
    assert utt.segments[1].end == pytest.approx(0.32503)
    assert [w.text for w in utt.words] == ["All", "mimsy", "were", "the", "borogoves"]
    assert utt.words[0].start == pytest.approx(0.22)
    assert utt.words[0].end == pytest.approx(0.385968)  # ao l


def test_est_agrees_with_htk_labels_of_same_utterance(realdata):
    est = read(realdata / "festival/merlin_testutt_001.utt")
    mono = read(realdata / "htk/merlin_testutt_001_mono.lab")
    full = read(realdata / "htk/merlin_testutt_001_full.lab")
    assert est.labels() == mono.labels() == full.labels()
    for a, b in zip(est.segments, mono.segments, strict=True):
        assert a.end == pytest.approx(b.end, abs=1e-5)


def test_htk_units_and_full_context(realdata):
    mono = read(realdata / "htk/merlin_testutt_001_mono.lab")
    assert mono.segments[0].end == pytest.approx(0.22)
    full = read(realdata / "htk/nnmnkwii_arctic_a0009_phone.lab")
    assert full.labels()[:4] == ["sil", "hh", "iy", "t"]
    assert any("full-context" in n for n in full.notes)


def test_xlabel_emu_zero_length_first_segment(realdata):
    utt = read(realdata / "htk/emuwebapp_dfg91_s1em_0666.MAU")
    assert utt.segments[0].label == "H#" and utt.segments[0].duration == 0
    assert any("zero-length" in n and "'H#'" in n for n in utt.notes)
    assert utt.segments[1].label == "<p:>"
    assert utt.segments[1].end == pytest.approx(0.879940)


def test_xlabel_separator_fields(realdata):
    utt = read(realdata / "festival/speechtools_key.lab")
    assert utt.labels() == ["x"] * 6  # "x; file sil1 ;": the label ends at the separator
    assert utt.end == pytest.approx(2.010820)


def test_textgrid_webmaus_mau_tier_and_words(realdata):
    utt = canonicalize(read(realdata / "textgrid/emuwebapp_ichmalemitherrndunnerer.TextGrid"))
    assert "phone tier: 'MAU'" in utt.notes
    assert [w.text for w in utt.words] == ["ich", "male", "mit", "herrn", "dunnerer"]
    assert utt.segments[0].label == "<p:>" and utt.segments[0].phone == "_"
    assert "?" in utt.phones()


def test_textgrid_tier_option(realdata):
    kan = read(realdata / "textgrid/emuwebapp_ichmalemitherrndunnerer.TextGrid", tier="KAN")
    assert "QIC" in kan.labels() and kan.transcription
    with pytest.raises(InputError, match="tier 'ORT' holds words, not phones; the phones are "
                                         "in tier 'MAU'"):
        read(realdata / "textgrid/emuwebapp_ichmalemitherrndunnerer.TextGrid", tier="ORT")
    with pytest.raises(InputError, match="no tier named 'nope'"):
        read(realdata / "textgrid/emuwebapp_K67MR003.TextGrid", tier="nope")


def test_textgrid_mfa_speaker_tiers(realdata):
    utt = read(realdata / "textgrid/polyglotdb_mfa_test_phones_speaker1_speaker2_yes.TextGrid")
    assert any("'Speaker1 - phones'" in n and "Speaker2 - phones" in n for n in utt.notes)
    assert utt.words and utt.words[0].text == "ASPIRIN"


def test_textgrid_empty_intervals_are_pauses_and_gaps_filled(realdata):
    utt = canonicalize(read(realdata / "textgrid/polyglotdb_mfa_test.TextGrid"))
    empties = [s for s in utt.segments if s.label == ""]
    assert empties and all(s.phone == "_" for s in empties)


def test_textgrid_hard_to_parse_read_like_praat(realdata):
    path = realdata / "textgrid/readtextgrid_hard-to-parse.TextGrid"
    utt = read(path, tier="! Fake Comment")
    assert utt.labels() == ["", '""', "Not a ! Comment"]
    assert [s.end for s in utt.segments] == pytest.approx([1, 2, 2.3])
    with pytest.raises(InputError, match="negative"):
        read(path, tier='Embedded "String" here')


def test_textgrid_utf16_from_praat(realdata):
    path = realdata / "textgrid/praat_utf16be_ipa_long.TextGrid"
    assert path.read_bytes()[:2] == b"\xfe\xff"
    utt = canonicalize(read(path))
    assert utt.phones() == ["_", "g", "u:", "t", "@", "n", "t", "a:", "k", "_"]
    assert utt.notes[0] == "decoded as utf-16-be"


def test_unknown_phone_error_names_file_and_line(realdata):
    path = realdata / "textgrid/praatio_bobby_phones_elan.TextGrid"
    with pytest.raises(FestvisError) as info:
        canonicalize(read(path))
    assert info.value.file == str(path) and info.value.line == 44
    assert "'PT'" in str(info.value)
