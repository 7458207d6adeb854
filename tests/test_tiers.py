"""Which TextGrid tier is read, and how: by name or number, words refused, KAN split.

A WebMAUS TextGrid has three tiers: ORT (words), KAN (each word's canonical
transcription, its phones written together) and MAU (the aligned phones). No
label may ever become one phone standing for a whole word.
"""

from __future__ import annotations

import json

import pytest

from festvis.cli import main
from festvis.errors import InputError, UnknownPhoneError
from festvis.phonesets import canonicalize, explain_guess, load_phoneset, split_sequence
from festvis.readers import read
from tests.conftest import REALDATA

MAUS = REALDATA / "textgrid/emuwebapp_K67MR003.TextGrid"


def _json(capsys, *args):
    assert main(["segments", *map(str, args), "--output-format", "json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_kan_tier_is_split_into_its_phones(capsys):
    kan = _json(capsys, MAUS, "--tier", "KAN")
    mau = _json(capsys, MAUS, "--tier", "MAU")
    phones = [s["phone"] for s in kan["segments"]]
    # Mittwoch kommt uns besuch passend: canonical /?Uns/ and /pas@nt/ where MAU aligned
    # the realised [Uns] and [pasnt]
    assert phones == ["_", "m", "I", "t", "v", "O", "x", "k", "O", "m", "t", "?", "U", "n",
                      "s", "b", "@", "z", "u:", "x", "p", "a", "s", "@", "n", "t", "_"]
    assert [p for p in phones if p not in ("?", "@")] == \
        [p for p in (s["phone"] for s in mau["segments"]) if p != "@"]
    # the word's 480 ms are shared evenly by its six phones, and times stay contiguous
    word = [s for s in kan["segments"] if s["label"] == "mItvOx"]
    assert len(word) == 6
    durations = [s["end"] - s["start"] for s in word]
    assert max(durations) == pytest.approx(min(durations))
    ends = [s["end"] for s in kan["segments"][:-1]]
    assert ends == [s["start"] for s in kan["segments"][1:]]
    assert any("canonical transcription" in n and "'MAU'" in n for n in kan["notes"])
    # a word-initial glottal stop gets at most GLOTTAL_SPLIT_MAX_S, the rest share evenly
    from festvis.phonesets import GLOTTAL_SPLIT_MAX_S

    uns = [s for s in kan["segments"] if s["label"] == "QUns"]
    assert [s["phone"] for s in uns] == ["?", "U", "n", "s"]
    word = uns[-1]["end"] - uns[0]["start"]
    assert word / 3 > GLOTTAL_SPLIT_MAX_S
    assert uns[0]["end"] - uns[0]["start"] == pytest.approx(GLOTTAL_SPLIT_MAX_S, abs=1e-6)
    rest = [s["end"] - s["start"] for s in uns[1:]]
    assert rest == pytest.approx([(word - GLOTTAL_SPLIT_MAX_S) / 3] * 3, abs=1e-6)


def test_no_label_becomes_its_first_letter(capsys):
    # --unknown warn on the KAN tier still splits (it is declared by name), never /m/ for
    # the whole word
    data = _json(capsys, MAUS, "--tier", "KAN", "--unknown", "warn")
    assert not any(s["label"] == "mItvOx" and s["end"] - s["start"] > 0.1
                   for s in data["segments"])
    # the feature guess has no first-character rule any more
    ps = load_phoneset("webmaus_sampa")
    assert explain_guess("mItvOx", ps) is None
    assert explain_guess("Qxyzzy", ps) is None


def test_word_tier_by_name_is_refused_naming_the_phone_tier(capsys):
    for tier in ("ORT", "ort", "1"):
        assert main(["segments", str(MAUS), "--tier", tier]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        assert "tier 'ORT' holds words, not phones" in err[0]
        assert "use --tier MAU" in err[0]


def test_words_in_a_tier_of_another_name_are_refused_even_with_warn():
    utt = read(MAUS, tier="KAN")
    utt.transcription = False       # as if the tier had a name festvis does not know
    utt.tier = "canon"
    for unknown in ("error", "warn"):
        with pytest.raises(UnknownPhoneError) as exc:
            canonicalize(utt, unknown=unknown)
        assert "tier 'canon' holds words or transcriptions, not phones" in exc.value.message
        assert "use --tier MAU" in exc.value.message
        assert exc.value.line is not None


def test_tier_by_number_counts_from_one_as_praat():
    by_number = read(MAUS, tier="3")
    assert by_number.tier == "MAU"
    by_name = read(MAUS, tier="MAU")
    assert [s.label for s in by_number.segments] == [s.label for s in by_name.segments]
    with pytest.raises(InputError) as exc:
        read(MAUS, tier="4")
    assert "tier number 4 does not exist: the TextGrid has 3 tiers" in exc.value.message
    with pytest.raises(InputError):
        read(MAUS, tier="0")


def test_split_sequence_prefers_fewest_pieces_and_refuses_unknown_pieces():
    ps = load_phoneset("webmaus_sampa")
    assert split_sequence("b@zu:x", ps) == (("b", "@", "z", "u:", "x"),
                                            ("b", "@", "z", "u:", "x"))
    assert split_sequence("haIs", ps)[0] == ("h", "aI", "s")
    assert split_sequence("a", ps) is None
    assert split_sequence("m§t", ps) is None
