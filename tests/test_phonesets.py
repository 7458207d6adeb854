"""Phone sets: canonical features, every shipped set, detection, unknown phones."""

from __future__ import annotations

import json
import re
import tomllib

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from festvis.errors import UnknownPhoneError, UsageError
from festvis.phonesets import (
    BACKNESS,
    HEIGHTS,
    _features,
    available_phonesets,
    canonical_phones,
    canonicalize,
    detect_phoneset,
    feature_distance,
    features,
    guess_phone,
    load_phoneset,
    nearest_phone,
)
from festvis.resources import data_dir
from festvis.segments import Segment, Utterance
from tests.conftest import REALDATA, require_file, require_tool

GERMAN_VOWELS = ["i:", "I", "y:", "Y", "e:", "E", "E:", "2:", "9", "u:", "U", "o:", "O",
                 "a:", "a", "@", "6"]
GERMAN_CONSONANTS = ["p", "b", "t", "d", "k", "g", "?", "pf", "ts", "tS", "f", "v", "s", "z",
                     "S", "Z", "C", "x", "h", "R", "m", "n", "N", "l", "j"]


def utt_of(labels, **kw) -> Utterance:
    segs = [Segment(lab, 0.1 * i, 0.1 * (i + 1), line=i + 1) for i, lab in enumerate(labels)]
    return Utterance(segments=segs, source="test.lab", **kw)


def test_canonical_inventory_has_features():
    phones = set(canonical_phones())
    assert set(GERMAN_VOWELS + GERMAN_CONSONANTS + ["aI", "aU", "OY", "_"]) == phones
    for p in GERMAN_VOWELS:
        f = features(p)
        assert f.kind == "vowel" and f.height in HEIGHTS and f.backness in BACKNESS
    for p in GERMAN_CONSONANTS:
        f = features(p)
        assert f.kind == "consonant" and f.place and f.manner
    assert features("_").kind == "pause"


def test_feature_values():
    assert features("u:").rounded and features("u:").long and features("u:").labial
    assert not features("i:").rounded and features("i:").height == "close"
    assert features("aI").parts == ("a", "I")
    assert features("pf").parts == ("p", "f") and features("pf").manner == "affricate"
    assert features("b").voiced and not features("p").voiced
    assert features("m").lips == "closure" and features("f").lips == "labiodental"
    assert features("S").lips == "protruded" and features("S").labial
    assert not features("t").labial


def test_features_of_non_canonical_phone():
    with pytest.raises(UnknownPhoneError, match="not a canonical"):
        features("AH0")


def test_nearest_phone_is_itself():
    for p in canonical_phones():
        assert nearest_phone(features(p)) == p
        assert feature_distance(features(p), features(p)) == 0


@pytest.mark.parametrize("name", available_phonesets())
def test_every_phoneset_loads_and_maps_to_canonical(name):
    ps = load_phoneset(name)
    canon = set(canonical_phones())
    assert ps.mapping or name == "sampa_de"
    for sym, phones in ps.mapping.items():
        assert phones and all(p in canon for p in phones), sym
    for sym in ps.pause | ps.nonspeech:
        assert ps.lookup(sym) == ("_",)


def test_unknown_phoneset_name():
    with pytest.raises(UsageError, match="available"):
        load_phoneset("klingon")


def test_loader_is_generic_any_toml_in_lexicon():
    names = {p.stem for p in data_dir("lexicon").glob("*.toml")
             if {"phones", "features", "inherit", "pause"} & set(
                 tomllib.loads(p.read_text(encoding="utf-8")))}
    assert names == set(available_phonesets())
    assert {"sampa_de", "mbrola_de", "webmaus_sampa", "mfa_de_ipa", "radio", "arpabet",
            "mfa_en_ipa", "sampa_en", "ipa"} <= names


def test_mbrola_variants():
    ps = load_phoneset("mbrola_de")
    assert ps.lookup("?aI") == ("?", "aI")
    assert ps.lookup("a:_loud") == ("a:",)
    assert ps.lookup("?a_soft") == ("?", "a")
    assert ps.lookup("_loud") is None  # a suffix alone is no phone
    assert ps.lookup("?") == ("?",)


def readme_phones(voice: str) -> set[str]:
    """The phone symbols listed in an MBROLA voice's readme table."""
    text = (REALDATA / "phonesets" / f"mbrolav_{voice}_{voice}.txt").read_text()
    listed = set()
    for line in text.splitlines():
        if voice in ("de1", "de8"):
            m = re.match(r"^(\S{1,3})\t", line)  # "p<TAB>Pier, aB"
        else:
            m = re.match(r"^\s+(\S{1,3})\s+\S+\s+\S+$", line)  # "  I  Sitz  zIts"
        if m and m.group(1) not in ("DDD", "Phone", "---"):
            listed.add(m.group(1))
    return listed


@pytest.mark.parametrize("voice", ["de1", "de4", "de6", "de8"])
def test_mbrola_readme_phones_known(voice):
    """Every phone listed in the voice's readme table maps (German and foreign)."""
    listed = readme_phones(voice)
    assert len(listed) > 20
    ps = load_phoneset("mbrola_de")
    assert sorted(p for p in listed if ps.lookup(p) is None) == []


def test_mfa_german_phones_all_known():
    meta = json.loads((REALDATA / "phonesets/mfamodels_german_mfa_v3.0.0_meta.json").read_text())
    ps = load_phoneset("mfa_de_ipa")
    assert [p for p in meta["phones"] if ps.lookup(p) is None] == []


def test_festival_radio_phones_all_known():
    require_tool("festival", "the radio phone set is read from Festival's own lib")
    from pathlib import Path

    scm = require_file(Path("/usr/share/festival/radio_phones.scm"),
                       "Festival's radio phone set (package festival)")
    body = scm.read_text().split("Phone set members", 1)[1]
    members = re.findall(r"^\s+\((\S+)\s+[+-]\s", body, flags=re.M)
    assert len(members) >= 45
    ps = load_phoneset("radio")
    assert [p for p in members if ps.lookup(p) is None] == []
    assert ps.lookup("pau") == ("_",) and ps.lookup("h#") == ("_",)


def test_arpabet_stress_digits():
    ps = load_phoneset("arpabet")
    assert ps.lookup("AA1") == ("a:",)
    assert ps.lookup("IY0") == ("i:",)
    assert ps.lookup("AH0") == ("@",)  # unstressed AH is a schwa
    assert ps.lookup("AH1") == ("a",)
    assert ps.lookup("sil") == ("_",)


def test_english_mapped_to_nearest_german():
    radio = load_phoneset("radio")
    assert radio.lookup("th") == ("s",) and radio.lookup("w") == ("U",)
    en_ipa = load_phoneset("mfa_en_ipa")
    assert en_ipa.lookup("tʲ") == ("t",)  # palatalisation stripped
    assert en_ipa.lookup("ɹ") == ("R",)


@pytest.mark.parametrize("labels, expected", [
    (["_", "h", "a", "l", "o:", "?aI"], "mbrola_de"),
    (["<p:>", "Q", "I", "C"], "webmaus_sampa"),
    (["pau", "ao", "l", "m", "ih"], "radio"),
    (["AE1", "S", "P", "ER0", "IH0", "N"], "arpabet"),
    (["ɡ", "uː", "t", "ə", "n", "t", "aː", "k"], "mfa_de_ipa"),
    (["m", "ɑ", "n", "t", "ɹ", "i", "ɒ", "ɫ"], "mfa_en_ipa"),
    (["{", "l", "I", "s", "@U"], "sampa_en"),
    (["a:", "b", "@"], "sampa_de"),
])
def test_detect_phoneset(labels, expected):
    assert detect_phoneset(labels) == expected


def test_detection_reported_in_notes():
    out = canonicalize(utt_of(["pau", "hh", "ay", "pau"]))
    assert out.phoneset == "radio"
    assert "phone set detected: radio (3 of 3 distinct labels known)" in out.notes
    assert out.phones() == ["_", "h", "aI", "_"]


def test_given_phoneset_wins():
    out = canonicalize(utt_of(["a", "t"]), "radio", unknown="warn")
    assert out.phoneset == "radio"
    assert not any("detected" in n for n in out.notes)


def test_unknown_phone_is_an_error_by_default():
    with pytest.raises(UnknownPhoneError) as info:
        canonicalize(utt_of(["a:", "b", "ʘ"]), "sampa_de")
    err = info.value
    assert err.file == "test.lab" and err.line == 3
    assert "'ʘ'" in str(err) and "--unknown warn" in str(err)
    assert "known in" not in str(err)  # no shipped set knows a click


@pytest.mark.parametrize("label, known_in", [
    ("AA1", "arpabet"),  # arpabet knows it only after its stress digit is taken off
    ("aa", "radio"),     # Festival's radio set spells a: as "aa"
    ("ʃ", "ipa"),
])
def test_unknown_phone_error_names_the_sets_that_know_it(label, known_in):
    """The README promises the hint; it also counts labels a set knows after normalizing."""
    with pytest.raises(UnknownPhoneError) as info:
        canonicalize(utt_of(["a:", label]), "sampa_de")
    hint = re.search(r"\(known in: ([^)]*)\)", str(info.value))
    assert hint is not None, str(info.value)
    names = hint.group(1).split(", ")
    assert known_in in names and "sampa_de" not in names
    assert all(load_phoneset(n).lookup(label) is not None for n in names)


def test_unknown_warn_maps_by_features_and_lists_every_phone():
    out = canonicalize(utt_of(["a:", "ɑː", "b", "ɑː", "tʰ"]), "sampa_de", unknown="warn")
    assert out.phones() == ["a:", "a:", "b", "a:", "t"]
    notes = [n for n in out.notes if n.startswith("unknown phone")]
    assert len(notes) == 2
    assert "'ɑː' (line 2, line 4)" in notes[0] and "'a:'" in notes[0]
    assert "'tʰ' (line 5)" in notes[1]


def test_unknown_warn_never_drops_or_silences():
    labels = ["ɬ", "ʍ", "ɣː"]
    with pytest.raises(UnknownPhoneError):
        canonicalize(utt_of(labels), "sampa_de")
    out = canonicalize(utt_of(labels), "sampa_de", unknown="warn")
    assert out.phones() == ["s", "U", "x"]
    assert len([n for n in out.notes if n.startswith("unknown phone")]) == 3


def test_ipa_chart_mapped_by_features():
    ps = load_phoneset("ipa")
    raw = tomllib.loads((data_dir("lexicon") / "ipa.toml").read_text(encoding="utf-8"))
    explicit = set(raw["phones"])
    checked = 0
    for sym in raw["features"]:
        if sym in explicit:
            continue
        feat = _features(sym, raw["features"][sym])
        assert ps.lookup(sym) == (nearest_phone(feat),)
        checked += 1
    assert checked > 100
    assert ps.lookup("ɯː") == ("u:",) and ps.lookup("β") == ("v",)
    assert ps.lookup("ɫ") == ("l",) and ps.lookup("ʃ") == ("S",)
    assert ps.lookup("tʃ") == ("tS",) and ps.lookup("ç") == ("C",)


def test_unmappable_phone_in_warn_mode_errors():
    with pytest.raises(UnknownPhoneError, match="cannot be mapped"):
        canonicalize(utt_of(["§§"]), "sampa_de", unknown="warn")


def test_guess_phone():
    assert guess_phone("AA1") == ("a:",)
    assert guess_phone("ɛ̃ː") in (("E",), ("E:",))
    assert guess_phone("§") is None


def test_nonspeech_listed():
    out = canonicalize(utt_of(["<p:>", "a", "<nib>", "<nib>"]), "webmaus_sampa")
    assert out.phones() == ["_", "a", "_", "_"]
    assert "non-speech label '<nib>' (2x) shown as a pause" in out.notes


def test_bad_unknown_mode():
    with pytest.raises(UsageError):
        canonicalize(utt_of(["a"]), "sampa_de", unknown="ignore")


def test_split_keeps_times_contiguous():
    out = canonicalize(utt_of(["IA"]), "mbrola_de")
    assert out.phones() == ["I", "6"]
    assert out.segments[0].end == pytest.approx(0.05)
    assert out.segments[1].end == pytest.approx(0.1)


# ---- properties -------------------------------------------------------------

ALL_SYMBOLS = sorted({sym for n in available_phonesets() for sym in load_phoneset(n).symbols})
LABELS = st.one_of(st.sampled_from(ALL_SYMBOLS), st.text(min_size=0, max_size=4))


@settings(max_examples=150, deadline=2000, derandomize=True)
@given(labels=st.lists(LABELS, min_size=1, max_size=12),
       durations=st.lists(st.integers(0, 200), min_size=12, max_size=12),
       phoneset=st.sampled_from([None, *available_phonesets()]))
def test_canonicalize_keeps_time_and_never_silences(labels, durations, phoneset):
    # A label that resembles no phone is an error that names its line; such labels are
    # then taken out (the rest keeps its durations), so that every example goes on to
    # the checks below rather than returning early.
    kept = list(zip(labels, durations, strict=False))
    while True:
        t, segs = 0.0, []
        for k, (lab, ms) in enumerate(kept):
            segs.append(Segment(lab, t, t + ms / 1000, line=k + 1))
            t += ms / 1000
        try:
            out = canonicalize(Utterance(segments=segs, source="p.lab"), phoneset,
                               unknown="warn")
            break
        except UnknownPhoneError as exc:
            assert "cannot be mapped" in str(exc) and exc.line is not None
            assert repr(kept[exc.line - 1][0]) in str(exc)
            del kept[exc.line - 1]
            assume(kept)
    labels = [lab for lab, _ in kept]
    canon = set(canonical_phones())
    assert all(s.phone in canon for s in out.segments)
    assert len(out.segments) >= len(segs)
    assert out.segments[0].start == 0 and out.end == pytest.approx(t)
    for a, b in zip(out.segments, out.segments[1:], strict=False):
        assert b.start == pytest.approx(a.end)
    ps = load_phoneset(out.phoneset)
    by_line: dict[int, list[str]] = {}
    for s in out.segments:
        by_line.setdefault(s.line, []).append(s.phone)
    for k, lab in enumerate(labels, start=1):
        silent = not lab.strip() or lab.strip() in ps.pause or ps.is_nonspeech(lab) \
            or ps.lookup(lab) == ("_",)
        if not silent:
            assert "_" not in by_line[k], (lab, by_line[k])


def test_phones_already_canonical_are_kept_as_they_are():
    """Canonicalizing twice changes nothing, even under a set that does not know the labels."""
    once = canonicalize(utt_of(["pau", "AA1", "B", "pau"]), "arpabet")
    assert once.phones() == ["_", "a:", "b", "_"]
    twice = canonicalize(once, "sampa_de")  # sampa_de knows neither AA1 nor B
    assert twice.phones() == once.phones()
    assert [s.label for s in twice.segments] == ["pau", "AA1", "B", "pau"]


def test_a_guess_says_what_it_was_made_from():
    from festvis.phonesets import explain_guess

    # a label the IPA chart knows: by its features; one another set knows: that set
    sampa = load_phoneset("sampa_de")
    assert explain_guess("ɑː", sampa) == (("a:",), "by the features of IPA 'ɑː'")
    assert explain_guess("AA1", sampa) == (("a:",), "as in phone set arpabet")


def test_a_few_sequences_among_many_phones_do_not_make_a_word_tier():
    """The word-tier refusal needs half the distinct labels to be phone sequences.

    Here 13 of 25 distinct labels are unknown to sampa_de (enough to look), but only 3
    of them are sequences of phones: a phone tier with a few run-together labels, which
    ``--unknown warn`` splits into their phones, rather than a tier of words.
    """
    known = ["a", "b", "m", "n", "t", "d", "s", "l", "i:", "u:", "o:", "e:"]
    ipa = ["ɑː", "ɛ", "ɔ", "ʊ", "ɪ", "ʃ", "ç", "ŋ", "ʁ", "ɐ"]
    words = ["mItvOx", "kOmt", "pas@nt"]
    out = canonicalize(utt_of([*known, *ipa, *words]), "sampa_de", unknown="warn")
    assert out.phones()[-10:] == ["k", "O", "m", "t", "p", "a", "s", "@", "n", "t"]
    assert out.phones()[:len(known)] == known
