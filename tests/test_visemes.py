"""Viseme selection and key-frame placement (festvis.visemes, viseme_maps/*.toml)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from festvis.errors import InputError, UnknownPhoneError, UsageError
from festvis.phonesets import canonicalize
from festvis.readers import read
from festvis.resources import available, data_dir
from festvis.segments import Segment, Utterance
from festvis.visemes import (
    CONTEXT_CLASSES,
    CORPUS_CONSONANTS,
    CORPUS_VOWELS,
    load_viseme_map,
    n_frames,
    parse_viseme_map,
    place_targets,
)

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).resolve().parents[1]


def utt_of(spec: str, *, start: float = 0.0) -> Utterance:
    """'_ 200 m 70 a 120' (phone, ms pairs) -> a canonical utterance."""
    words = spec.split()
    segs, t = [], start
    for ph, ms in zip(words[::2], words[1::2], strict=True):
        d = float(ms) / 1000
        segs.append(Segment(ph, t, t + d, phone=ph))
        t += d
    return Utterance(segs)


def read_data(name: str) -> Utterance:
    return canonicalize(read(DATA / name))


def paper_table(targets, fps=25.0):
    """(viseme as the paper writes it, first frame, last frame), frames counted from 1."""
    return [(t.label, t.frames[0] + 1, t.frames[1] + 1) for t in targets]


# --------------------------------------------------------------------------- the paper


def test_guten_tag_reproduces_the_papers_key_frame_table():
    """Section 4 of the paper, "Guten Tag", 55 frames at 25 frames/s.

    Segments and their start frames:   _ 1  g 12  u: 14  t 20  @ 24  n 27  t 30  a: 33  k 40  _ 44
    Visemes and their frames:          _ 1-8, /ugu/ 12, u: 16-17, /utu/ 20, /iti/ 22, @ 25,
                                       /9n9/ 27, /ata/ 30, a: 35-36, /aka/ 40, _ 47-55
    """
    utt = read_data("guten_tag_paper.pho")
    fps = 25.0
    assert [round(s.start * fps) + 1 for s in utt.segments] == [1, 12, 14, 20, 24, 27, 30, 33,
                                                                 40, 44]
    assert utt.phones() == ["_", "g", "u:", "t", "@", "n", "t", "a:", "k", "_"]
    assert n_frames(utt.duration, fps) == 55
    paper = [
        ("_", 1, 8),
        ("/ugu/", 12, 12),
        ("u:", 16, 17),
        ("/utu/", 20, 20),
        ("/iti/", 22, 22),
        ("@", 25, 25),
        ("/9n9/", 27, 27),
        ("/ata/", 30, 30),
        ("a:", 35, 36),
        ("/aka/", 40, 40),
        ("_", 47, 55),
    ]
    targets = place_targets(utt, "paper", fps)
    assert paper_table(targets) == paper
    # every frame of a hold is a key frame (the paper's "1-8"), times are frame times
    for t in targets:
        assert t.knots == tuple(k / fps for k in range(t.frames[0], t.frames[1] + 1))


def test_default_map_differs_from_the_paper_as_documented():
    utt = read_data("guten_tag_paper.pho")
    targets = place_targets(utt, "default", 25.0)
    labels = [t.label for t in targets]
    # one context per consonant, from the following vowel; schwa is /i_i/ in both directions
    assert labels == ["_", "/ugu/", "u:", "/iti/", "@", "/ana/", "/ata/", "a:", "/aka/", "_"]
    # exact times: consonants at their centre, long vowels held 40 ms around theirs
    by = {t.label: t for t in targets}
    g = utt.segments[1]
    assert by["/ugu/"].time == pytest.approx(0.5 * (g.start + g.end))
    u = utt.segments[2]
    assert by["u:"].time == pytest.approx(0.5 * (u.start + u.end) - 0.02)
    assert by["u:"].end == pytest.approx(0.5 * (u.start + u.end) + 0.02)
    assert all(t.frames is None for t in targets)
    # pause held 120 ms away from speech, to the utterance's edges
    assert targets[0].time == 0.0 and targets[0].end == pytest.approx(0.44 - 0.12)
    assert targets[-1].time == pytest.approx(1.72 + 0.12) and targets[-1].end == 2.2


def test_default_map_is_independent_of_the_frame_rate():
    utt = read_data("guten_tag_wie_geht_es_ihnen.pho")
    a = place_targets(utt, "default", 25.0)
    b = place_targets(utt, "default", 100.0)
    assert [(t.viseme, t.time, t.end) for t in a] == [(t.viseme, t.time, t.end) for t in b]


def test_paper_map_at_100_fps_keeps_its_frame_rules():
    # the paper's rules are stated in frames: three frames of margin, two-frame holds
    utt = read_data("guten_tag_paper.pho")
    targets = place_targets(utt, "paper", 100.0)
    first, last = targets[0], targets[-1]
    assert first.frames == (0, 43 - 3)
    assert last.frames == (172 + 3, 219)
    u = next(t for t in targets if t.viseme == "u:")
    assert u.frames[1] - u.frames[0] == 1


# --------------------------------------------------------------------------- coverage


@pytest.mark.parametrize("name", ["paper", "default"])
def test_every_canonical_phone_has_a_rule(name):
    with (REPO / "lexicon" / "sampa_de.toml").open("rb") as fh:
        phones = set(tomllib.load(fh)["features"])
    vmap = load_viseme_map(name)
    assert phones - set(vmap.phones()) == set()
    for extra in ("dZ", "z"):
        assert vmap.kind(extra) == "consonant"


@pytest.mark.parametrize("name", ["paper", "default"])
def test_maps_call_only_for_corpus_visemes(name):
    vmap = load_viseme_map(name)
    corpus = {"_", *CORPUS_VOWELS, *(c + k + c for k in CORPUS_CONSONANTS
                                     for c in CONTEXT_CLASSES)}
    assert vmap.visemes() <= corpus
    # every vowel, schwa included, has a context class in both directions
    assert all(r.anticipatory_class in CONTEXT_CLASSES and r.carryover_class in CONTEXT_CLASSES
               for r in vmap.vowels.values())


def test_shipped_maps_are_listed():
    assert {"paper", "default"} <= set(available("viseme_maps"))
    assert (data_dir("viseme_maps") / "default.toml").read_text().count("# ") > 20


# --------------------------------------------------------------------------- rules


def test_diphthong_gives_two_targets_onset_and_offset_vowel():
    utt = utt_of("_ 200 m 60 aI 200 n 70 _ 200")
    t = [x for x in place_targets(utt, "default", 25.0) if x.phone == "aI"]
    seg = utt.segments[2]
    assert [(x.viseme, x.role) for x in t] == [("a", "diphthong"), ("I", "diphthong")]
    assert t[0].time == pytest.approx(seg.start + 0.25 * seg.duration)
    assert t[1].time == pytest.approx(seg.start + 0.75 * seg.duration)
    # the consonant after the diphthong takes its offset's class (I -> i) as preceding context
    n = next(x for x in place_targets(utt, "default", 25.0) if x.phone == "n")
    assert n.viseme == "ini"
    m = next(x for x in place_targets(utt, "default", 25.0) if x.phone == "m")
    assert m.viseme == "ama"


@pytest.mark.parametrize("affricate, parts", [("pf", ("p", "f")), ("ts", ("t", "s")),
                                              ("tS", ("t", "S")), ("dZ", ("d", "Z"))])
def test_affricates_are_two_targets(affricate, parts):
    utt = utt_of(f"_ 200 a 100 {affricate} 120 u: 150 _ 200")
    t = [x for x in place_targets(utt, "default", 25.0) if x.phone == affricate]
    assert tuple(x.part for x in t) == parts
    assert [x.viseme for x in t] == [f"u{p}u" for p in parts]
    assert t[0].time < t[1].time
    # the paper map's "both": first part in the preceding, second in the following context
    t = [x for x in place_targets(utt, "paper", 25.0) if x.phone == affricate]
    assert [x.viseme for x in t] == [f"a{parts[0]}a", f"u{parts[1]}u"]


def test_phones_missing_from_the_corpus_take_the_nearest_corpus_consonant():
    utt = utt_of("_ 200 z 90 i: 150 _ 200")
    z = next(x for x in place_targets(utt, "default", 25.0) if x.phone == "z")
    assert (z.viseme, z.part, z.label) == ("isi", "s", "/isi/")


def test_glottal_stop_has_no_target_of_its_own():
    utt = read_data("oma.pho")
    targets = place_targets(utt, "default", 25.0)
    assert "?" not in {t.phone for t in targets}
    assert [t.viseme for t in targets] == ["_", "o:", "ama", "a", "_"]


def test_pause_held_away_from_speech_and_short_pause_collapses_to_its_centre():
    utt = utt_of("_ 500 a 100 _ 100 a 100 _ 500")
    targets = place_targets(utt, "default", 25.0)
    pauses = [t for t in targets if t.role == "pause"]
    assert pauses[0].time == 0.0 and pauses[0].end == pytest.approx(0.38)
    # 100 ms pause between speech: shorter than two margins -> one key frame at its centre
    assert pauses[1].time == pauses[1].end == pytest.approx(0.65)
    assert pauses[2].time == pytest.approx(0.92) and pauses[2].end == pytest.approx(1.3)
    # knots of a hold are at most one frame apart
    import numpy as np

    assert np.max(np.diff(pauses[0].knots)) <= 1 / 25 + 1e-12


def consonant_visemes(utt, **context):
    """The consonant visemes of ``utt`` under the default map with other context settings."""
    from dataclasses import replace

    base = load_viseme_map("default")
    vmap = replace(base, context=replace(base.context, **context))
    return [t.viseme for t in place_targets(utt, vmap, 25.0) if t.role == "consonant"]


def test_context_policies():
    # "Strumpf": three consonants before U, two after it; every policy finds U
    strumpf = read_data("strumpf.pho")
    rounded = ["uSu", "utu", "uRu", "umu", "upu", "ufu"]
    assert consonant_visemes(strumpf) == rounded
    assert consonant_visemes(strumpf, policy="preceding") == rounded
    # reach 0: only a vowel directly beside; S and t fall back to the nearest vowel
    assert consonant_visemes(strumpf, reach=0, fallback="nearest") == rounded
    utt = utt_of("_ 200 a 100 s 80 t 80 i: 100 _ 200")
    assert consonant_visemes(utt, policy="following") == ["isi", "iti"]
    assert consonant_visemes(utt, policy="preceding") == ["asa", "ata"]
    assert consonant_visemes(utt, policy="nearest") == ["asa", "iti"]
    assert consonant_visemes(utt, policy="both") == ["asa", "isi", "ata", "iti"]
    assert consonant_visemes(utt, policy="both", reach=0) == ["asa", "iti"]
    assert consonant_visemes(utt, policy="following", reach=0, fallback="preceding") == [
        "asa", "iti"]
    # the glottal stop does not count as a consonant between (it has no gesture)
    utt = utt_of("_ 200 a 100 ? 30 t 80 i: 100 _ 200")
    assert consonant_visemes(utt, policy="preceding", reach=0) == ["ata"]


def test_consonants_between_pauses_use_the_isolated_class():
    utt = utt_of("_ 200 p 80 s 100 t 80 _ 200")
    assert [t.viseme for t in place_targets(utt, "default", 25.0)
            if t.role == "consonant"] == ["apa", "asa", "ata"]


# --------------------------------------------------------------------------- edge cases


@pytest.mark.parametrize("name", ["paper", "default"])
def test_edge_cases_give_targets_in_time_order(name):
    cases = [
        utt_of("a: 100"),
        utt_of("t 100"),
        utt_of("_ 1000"),
        utt_of("_ 0"),
        utt_of("? 50"),
        utt_of("_ 200 a 0 m 0 a 100 _ 0"),
        utt_of("_ 30000 a 100 _ 30000"),
        Utterance([]),
    ]
    for utt in cases:
        targets = place_targets(utt, name, 25.0)
        assert targets, utt
        times = [k for t in targets for k in t.knots]
        assert times == sorted(times)
        assert all(0.0 <= k <= max(utt.duration, 1 / 25) for k in times)
        for t in targets:
            assert t.time <= t.end
    assert [t.role for t in place_targets(utt_of("? 50"), name, 25.0)] == ["rest"]


def test_unknown_phone_names_file_and_line(tmp_path):
    utt = Utterance([Segment("Q", 0.0, 0.1, phone="Q", line=7)], source="x.pho")
    with pytest.raises(UnknownPhoneError, match=r"x\.pho:7: .*'Q'"):
        place_targets(utt, "default", 25.0)
    with pytest.raises(InputError, match="canonical"):
        place_targets(Utterance([Segment("a", 0.0, 0.1)]), "default", 25.0)


def test_bad_map_files_are_reported(tmp_path):
    with pytest.raises(UsageError, match=r"available: .*default"):
        load_viseme_map("nonexistent")
    bad = tmp_path / "bad.toml"
    bad.write_text("[placement]\nsnap = 'sometimes'\n")
    with pytest.raises(InputError, match=r"bad\.toml: placement\.snap"):
        load_viseme_map(bad)
    bad.write_text("[vowels]\n'a' = { viseme = 'a', class = 'o' }\n")
    with pytest.raises(InputError, match="context class"):
        load_viseme_map(bad)
    bad.write_text("[consonants]\n'q' = { as = 'Q' }\n")
    with pytest.raises(InputError, match="corpus consonants"):
        load_viseme_map(bad)
    bad.write_text("this is = = not toml")
    with pytest.raises(InputError, match="invalid TOML"):
        load_viseme_map(bad)
    with pytest.raises(InputError, match="no such"):
        load_viseme_map(tmp_path / "missing.toml")
    bad.write_bytes(bytes(range(256)))  # was a UnicodeDecodeError traceback
    with pytest.raises(InputError, match=r"bad\.toml: not UTF-8 text"):
        load_viseme_map(bad)


@pytest.mark.parametrize("fps", [0, -5, float("nan"), float("inf"), 1e6, True])
def test_frame_rates_out_of_range_are_usage_errors(fps):
    # inf was an OverflowError traceback from n_frames
    with pytest.raises(UsageError, match="frame rate must be more than 0"):
        place_targets(utt_of("_ 100 a: 100 _ 100"), "default", fps)


# --------------------------------------------------------------------------- properties

_PHONES = ["_", "a", "a:", "i:", "I", "u:", "U", "O", "y:", "9", "@", "6", "aI", "aU", "OY",
           "p", "b", "m", "f", "v", "t", "d", "s", "z", "n", "l", "S", "C", "k", "g", "N", "x",
           "R", "h", "?", "pf", "ts", "tS", "dZ", "j", "Z"]


@settings(max_examples=60, deadline=None)
@given(pairs=st.lists(st.tuples(st.sampled_from(_PHONES), st.integers(0, 3000)), max_size=15),
       name=st.sampled_from(["paper", "default"]), fps=st.sampled_from([25.0, 50.0, 100.0]))
def test_every_phone_gets_its_targets_inside_its_segment(pairs, name, fps):
    utt = utt_of(" ".join(f"{p} {ms}" for p, ms in pairs))
    vmap = load_viseme_map(name)
    targets = place_targets(utt, vmap, fps)
    counts: dict[int, int] = {}
    for t in targets:
        counts[t.segment] = counts.get(t.segment, 0) + 1
        if t.segment < 0:
            assert t.role == "rest"
            continue
        seg = utt.segments[t.segment]
        if vmap.placement.snap == "none":
            assert seg.start <= t.time <= t.end <= seg.end, (t, seg)
        elif t.role != "long-vowel":  # a snapped long vowel's hold may start before
            # a snapped key frame lies up to a frame before the time it stands for, and
            # never after the utterance's last frame
            last = (n_frames(utt.duration, fps) - 1) / fps
            assert min(seg.start - 1 / fps, last) - 1e-9 <= t.time <= t.end <= seg.end + 1e-9
    for i, seg in enumerate(utt.segments):
        kind = vmap.kind(seg.phone)
        expected = {"pause": 1, "vowel": 1, "diphthong": 2}.get(kind)
        if seg.phone == "?":
            expected = 0
        elif kind == "consonant":
            parts = len(vmap.consonants[seg.phone].parts)
            assert counts.get(i, 0) in (parts, 2), seg  # two parts, or two contexts
            continue
        assert counts.get(i, 0) == expected, seg
    assert [t.time for t in targets] == sorted(t.time for t in targets)


def test_a_vowel_needs_both_context_classes():
    base = {"viseme": "a", "class": "a"}
    for rule in ({"viseme": "a", "anticipatory_class": "a"},
                 {"viseme": "a", "carryover_class": "a"}):
        with pytest.raises(InputError, match="needs 'class' \\(or 'anticipatory_class' and "):
            parse_viseme_map({"vowels": {"a": rule}}, name="t", path=Path("t.toml"))
    rule = parse_viseme_map({"vowels": {"a": base}}, name="t").vowels["a"]
    assert (rule.anticipatory_class, rule.carryover_class) == ("a", "a")


def test_context_reach_defaults_to_any_number_of_consonants():
    """A map that does not set reach behaves as the default map's ``reach = -1``."""
    raw = tomllib.loads((data_dir("viseme_maps") / "default.toml").read_text(encoding="utf-8"))
    assert raw["context"]["reach"] == -1
    del raw["context"]["reach"]
    implicit = parse_viseme_map(raw, name="implicit")
    assert implicit.context.reach == -1
    # Strumpf: S t R before U, all three in the U's context
    utt = canonicalize(read(DATA / "strumpf.pho"))
    default = [(t.viseme, t.time) for t in place_targets(utt, "default", 25.0)]
    assert [(t.viseme, t.time) for t in place_targets(utt, implicit, 25.0)] == default


def test_a_zero_length_long_vowel_after_pauses_keeps_the_targets_in_time_order():
    """Found by the property test above: with the paper map at 25 fps a hold that ends at
    the key frame of a zero-length /a:/ reached back over the pause before it
    (times 0.0, 0.04, 0.0)."""
    utt = utt_of("_ 20 _ 40 a: 0")
    targets = place_targets(utt, load_viseme_map("paper"), 25)
    times = [t.time for t in targets]
    assert times == sorted(times)
    assert targets[-1].role == "long-vowel" and targets[-1].time == pytest.approx(0.04)
