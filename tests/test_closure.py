"""The lips stay closed through every p, b, m in every video frame, at any frame rate.

Physically the lips are closed during the whole occlusion of a bilabial stop or
nasal, so every video frame whose time ``k / fps`` falls inside a p, b or m
segment (``start <= k / fps < end``) must show closed lips (aperture <= 1 mm),
whatever the frame rate and for every built-in coarticulation model. The default
viseme map holds the bilabial targets from onset to release; these tests check
the result on real segmentations: the test phone files, espeak-ng's running
speech and Festival's kal voice (English). The labiodentals (f, v) hold the
lower-lip-to-teeth contact the same way (within 1.8 mm, the README's figure: the
corpus targets themselves lie between 0.17 and 0.78 mm).

``python scripts/report_closure.py`` prints the figures behind these tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import require_tool

from festvis.coarticulation import get_model
from festvis.curves import compute_curves
from festvis.errors import InputError
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read
from festvis.visemes import load_viseme_map, parse_viseme_map, place_targets, select_targets

DATA = Path(__file__).parent / "data"
MODELS = ["spline", "pchip", "cohen-massaro", "cosi", "ohman", "linear"]
FPS = [25.0, 30.0, 100.0]
BILABIALS = ("p", "b", "m")
LABIODENTALS = ("f", "v")
CLOSED_MM = 1.0
CONTACT_MM = 1.8  # the README's figure for every f, v frame (MakeHuman head: ohman 1.75 mm)
#: the f of pf, over its last 30 ms, while the lower lip is still moving from the p
#: closure to the teeth (cohen-massaro: 1.61 mm at 100 fps); the README claims no figure
PF_CONTACT_MM = 2.0
#: phone files and how many p, b, m each has
PHO = {"mama.pho": 2, "oma.pho": 1, "abend.pho": 1, "lampe.pho": 2}
#: espeak-ng sentences and how many p, b, m espeak-ng gives each (at least)
ESPEAK = {"Mama baut eine Mauer": 4, "Peter bringt Milch um acht": 4}
FESTIVAL_TEXT = "Bob may pay me a bomb."


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def espeak_utts(tmp_path_factory):
    from festvis.tts.espeak import synthesize

    tmp = tmp_path_factory.mktemp("espeak")
    out = {}
    for i, text in enumerate([*ESPEAK, "Vier Affen fahren Wagen"]):
        utt, _wav = synthesize(text, wav_out=tmp / f"{i}.wav")
        out[text] = canonicalize(utt, "espeak_de")
    return out


@pytest.fixture(scope="module")
def festival_utt(tmp_path_factory):
    require_tool("festival", "the kal voice's English running speech")
    from festvis.tts.festival import run_festival

    run = run_festival(FESTIVAL_TEXT, tmp_path_factory.mktemp("festival"), voice="kal_diphone")
    return canonicalize(run.utterance)


def frames_inside(times: np.ndarray, seg) -> np.ndarray:
    """Frames whose time lies in ``[seg.start, seg.end)``."""
    return np.flatnonzero((times >= seg.start - 1e-9) & (times < seg.end - 1e-9))


def check_held(utt, model, coarticulation, fps, phones, measure, limit, n_expected=None):
    """Every frame inside every segment of ``phones`` has ``measure <= limit``."""
    curves = compute_curves(utt, model, coarticulation=coarticulation, fps=fps)
    values = curves.measures()[measure]
    segs = [s for s in utt.segments if s.phone in phones]
    if n_expected is not None:
        assert len(segs) >= n_expected, [s.phone for s in utt.segments]
    assert segs
    checked = 0
    for seg in segs:
        k = frames_inside(curves.times, seg)
        checked += len(k)
        worst = values[k].max() if len(k) else 0.0
        assert worst <= limit, (coarticulation, fps, seg.phone, seg.start, seg.end,
                                np.round(values[k], 2).tolist())
    assert checked > 0  # some frames were checked at all


@pytest.mark.parametrize("fps", FPS)
@pytest.mark.parametrize("coarticulation", MODELS)
@pytest.mark.parametrize("name", sorted(PHO))
def test_every_frame_of_every_bilabial_is_closed_in_the_test_phone_files(model, name,
                                                                       coarticulation, fps):
    utt = canonicalize(read(DATA / name))
    check_held(utt, model, coarticulation, fps, BILABIALS, "lip_aperture_mm", CLOSED_MM,
               PHO[name])


@pytest.mark.parametrize("fps", FPS)
@pytest.mark.parametrize("coarticulation", MODELS)
@pytest.mark.parametrize("text", sorted(ESPEAK))
def test_every_frame_of_every_bilabial_is_closed_in_espeak_running_speech(
        model, espeak_utts, text, coarticulation, fps):
    check_held(espeak_utts[text], model, coarticulation, fps, BILABIALS, "lip_aperture_mm",
               CLOSED_MM, ESPEAK[text])


@pytest.mark.parametrize("fps", FPS)
@pytest.mark.parametrize("coarticulation", MODELS)
def test_every_frame_of_every_bilabial_is_closed_in_festival_running_speech(
        model, festival_utt, coarticulation, fps):
    # Bob may pay me a bomb: b b m p m b m (7 bilabials, English kal voice)
    check_held(festival_utt, model, coarticulation, fps, BILABIALS, "lip_aperture_mm",
               CLOSED_MM, 7)


@pytest.mark.parametrize("fps", FPS)
@pytest.mark.parametrize("coarticulation", MODELS)
def test_the_lower_lip_touches_the_teeth_in_every_frame_of_f_and_v(
        model, espeak_utts, coarticulation, fps):
    check_held(espeak_utts["Vier Affen fahren Wagen"], model, coarticulation, fps,
               LABIODENTALS, "lowerlip_teeth_mm", CONTACT_MM, 4)
    utt = canonicalize(read(DATA / "guten_tag_wie_geht_es_ihnen.pho"))  # the /v/ of "wie"
    check_held(utt, model, coarticulation, fps, LABIODENTALS, "lowerlip_teeth_mm",
               CONTACT_MM, 1)


@pytest.mark.parametrize("coarticulation", MODELS)
def test_the_p_of_pf_closes_the_lips_in_the_first_half(model, coarticulation):
    utt = canonicalize(read(DATA / "strumpf.pho"))
    (seg,) = [s for s in utt.segments if s.phone == "pf"]
    c = compute_curves(utt, model, coarticulation=coarticulation, fps=100.0)
    meas = c.measures()
    k = frames_inside(c.times, seg)
    # the p closure releases into the f constriction at the middle: closed before it
    # (the frame at the middle shows the release); the lower lip then moves from
    # the upper lip to the teeth, which the dominance models take about 20 ms for
    # (the p's carry-over), so the contact is checked over the last 30 ms
    mid = 0.5 * (seg.start + seg.end)
    first = k[c.times[k] < mid - 1e-6]
    assert len(first) and meas["lip_aperture_mm"][first].max() <= CLOSED_MM
    last = k[c.times[k] >= seg.end - 0.03 - 1e-6]
    assert len(last) == 3 and meas["lowerlip_teeth_mm"][last].max() <= PF_CONTACT_MM


@pytest.mark.parametrize("coarticulation", MODELS)
@pytest.mark.parametrize("fps", [25.0, 100.0])
def test_the_mouth_still_opens_on_the_vowels_between_bilabials(model, coarticulation, fps):
    """Closure is not bought by a mouth that never opens: /a/ of Mama opens wide."""
    for name in ("mama.pho", "lampe.pho"):
        utt = canonicalize(read(DATA / name))
        c = compute_curves(utt, model, coarticulation=coarticulation, fps=fps)
        ap = c.measures()["lip_aperture_mm"]
        vowels = [seg for seg in utt.segments if seg.phone == "a"]
        assert len(vowels) == {"mama.pho": 2, "lampe.pho": 1}[name]
        for seg in vowels:
            # the vowel target /a/ is 15 mm; its neighbours hold the lips shut
            k = frames_inside(c.times, seg)
            assert len(k) and ap[k].max() > 8.0, (name, seg)


def test_the_default_map_holds_bilabials_and_labiodentals_over_the_segment():
    vmap = load_viseme_map("default")
    for phone in (*BILABIALS, *LABIODENTALS):
        assert vmap.consonants[phone].hold == ((0.0, 1.0),)
    assert vmap.consonants["pf"].hold == ((0.0, 0.5), (0.5, 1.0))
    assert vmap.consonants["t"].hold is None
    assert all(rule.hold is None for rule in load_viseme_map("paper").consonants.values())
    utt = canonicalize(read(DATA / "mama.pho"))
    for fps in FPS:
        targets = place_targets(utt, "default", fps)
        held = [t for t in targets if t.role == "consonant"]
        assert [t.viseme for t in held] == ["ama", "ama"]
        for t in held:
            seg = utt.segments[t.segment]
            assert (t.time, t.end) == (seg.start, seg.end) and t.held
            # a knot at both ends and at every video frame in between
            inner = [k / fps for k in range(int(seg.start * fps) - 1, int(seg.end * fps) + 2)
                     if seg.start + 1e-4 < k / fps < seg.end - 1e-4]
            assert t.knots == (seg.start, *inner, seg.end)


def test_a_hold_in_two_contexts_is_split_and_a_snapped_hold_takes_the_frames_inside():
    raw = {"placement": {"snap": "floor"}, "context": {"policy": "both"},
           "vowels": {"a": {"viseme": "a", "class": "a"}},
           "consonants": {"m": {"hold": [0.0, 1.0]}}}
    utt = canonicalize(read(DATA / "mama.pho"))
    snapped = place_targets(utt, parse_viseme_map(raw, name="t"), 25.0)
    (first,) = [t for t in snapped if t.segment == 1]  # utterance-initial: one context
    seg = utt.segments[1]
    k0, k1 = int(np.ceil(seg.start * 25 - 1e-6)), int(np.floor(seg.end * 25 + 1e-6))
    assert first.frames == (k0, k1) and first.knots == tuple(k / 25 for k in range(k0, k1 + 1))
    raw["placement"]["snap"] = "none"
    second = [t for t in place_targets(utt, parse_viseme_map(raw, name="t"), 25.0)
              if t.segment == 3]
    seg = utt.segments[3]
    assert [t.context for t in second] == ["a", "a"]
    assert (second[0].time, second[0].end, second[1].end) == pytest.approx(
        (seg.start, 0.5 * (seg.start + seg.end), seg.end))


@pytest.mark.parametrize("hold, message", [
    ([0.5, 0.2], "increasing order"),
    ([0.0, 1.5], "fractions of the segment"),
    ("all", r"hold must be \[start, end\]"),
    ([[0.0, 1.0]], r"hold must be \[start, end\]"),
])
def test_a_bad_hold_is_an_error_naming_the_file(hold, message):
    raw = {"consonants": {"m": {"hold": hold}}}
    with pytest.raises(InputError, match=message) as err:
        parse_viseme_map(raw, name="bad", path=Path("bad.toml"))
    assert "bad.toml" in str(err.value) and "'m'" in str(err.value)
    raw = {"consonants": {"pf": {"parts": ["p", "f"], "hold": [[0.0, 0.6], [0.5, 1.0]]}}}
    with pytest.raises(InputError, match="one per part"):
        parse_viseme_map(raw, name="bad", path=Path("bad.toml"))


def test_dominance_models_keep_a_held_bilabial_at_its_target(model):
    """tau = 0 inside the hold: the bilabial outweighs the open vowels all through it."""
    utt = canonicalize(read(DATA / "mama.pho"))
    targets = select_targets(utt, "default", 100.0, model)
    seg = utt.segments[3]  # the second /m/
    t = np.linspace(seg.start, seg.end, 21)
    ama = model.alpha_of("ama")
    for name in ("cohen-massaro", "cosi", "ohman"):
        alpha = get_model(name).trajectory(utt.segments, targets, t)
        assert np.abs(alpha[:, 1:4] - ama[1:4]).max() < 0.05, name  # lips
        assert np.abs(alpha[:, 0] - ama[0]).max() < 0.25, name  # jaw1
