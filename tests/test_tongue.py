"""The tongue channels: targets from phone features, coarticulation, curves, model files.

What the render makes of them is ``test_tongue_video.py``; here: the targets follow the
phonetics the module docstring of :mod:`festvis.tongue` gives, every coarticulation
model moves the channels between them, the curves write them, the rig keeps the tip
inside the mouth, and a model without tongue data (an older file, a model built from a
corpus without tongue points) still loads, computes curves and renders a neutral tongue.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from festvis.api import read_text
from festvis.coarticulation import available_models
from festvis.curves import compute_curves, curves_csv, curves_json
from festvis.errors import ModelError
from festvis.model import load_model, load_model_file, save_model
from festvis.model.modelfile import model_to_arrays
from festvis.phonesets import canonicalize
from festvis.segments import Segment, Utterance
from festvis.tongue import CHANNELS, floor_tongue, phone_target, target_values, vowel_target

DATA = Path(__file__).parent / "data"
OLD_HEAD = DATA / "procedural_head_2026-12-16.npz"
TIP_H, TIP_A, BODY_H, BODY_F = range(4)


@pytest.fixture(scope="module")
def head():
    return load_model()


def utt_of(pho: str):
    return canonicalize(read_text(pho, format="pho"))


def test_vowel_targets_follow_height_and_backness():
    i, a, u, e = (vowel_target(v) for v in ("i:", "a:", "u:", "e:"))
    assert i[BODY_H] > e[BODY_H] > 0 > a[BODY_H]  # close above mid above open
    assert u[BODY_H] > 0 > a[BODY_H]
    assert i[BODY_F] > 0 > u[BODY_F]  # front vs back
    assert abs(a[BODY_F]) < 1e-9  # /a/ central
    assert np.allclose(vowel_target("aI"), vowel_target("a"))  # a diphthong: its first part


def test_consonant_targets_by_place():
    for c in ("t", "d", "n", "l", "s", "z"):
        t = phone_target(c, "a")
        assert t[TIP_H] >= 19.0, c  # up to (and past) the ridge, 19 mm above the resting tip
        assert t[TIP_A] < 5.0, c  # not between the teeth
    dental = phone_target("s", "a", dental=True)
    assert dental[TIP_A] > 10.0 and dental[TIP_H] < 10.0  # forward, at the teeth's level
    k_i, k_u = phone_target("k", "i"), phone_target("k", "u")
    assert k_i[BODY_H] > vowel_target("a")[BODY_H] and k_i[TIP_H] < 5.0  # dorsal, tip down
    assert k_i[BODY_F] > k_u[BODY_F]  # the fronted /k/ of /kiː/
    # no lingual gesture: the tongue of the context vowel
    for c in ("p", "b", "m", "f", "v", "h"):
        assert np.allclose(phone_target(c, "a"), vowel_target("a")), c
        assert np.allclose(phone_target(c, "i"), vowel_target("i:")), c
    assert np.allclose(phone_target("_"), 0.0)


def test_dental_labels_keep_their_place():
    utt = Utterance(segments=[Segment("sil", 0.0, 0.2), Segment("TH", 0.2, 0.3),
                              Segment("IH", 0.3, 0.45), Segment("S", 0.45, 0.55),
                              Segment("sil", 0.55, 0.8)], phoneset="arpabet")
    utt = canonicalize(utt, "arpabet")
    curves = compute_curves(utt)
    values = target_values(curves.targets, utt)
    by_segment = {t.segment: v for t, v in zip(curves.targets, values, strict=True)}
    assert by_segment[1][TIP_A] > 10.0  # TH (as German s): dental
    assert by_segment[3][TIP_A] < 5.0  # S: alveolar


@pytest.mark.parametrize("name", available_models())
def test_every_model_moves_the_tongue(head, name):
    curves = compute_curves(utt_of("_ 150\na 150\nn 90\na 150\n_ 150\n"), head,
                            coarticulation=name)
    assert curves.tongue.shape == (curves.n_frames, len(CHANNELS))
    assert np.all(np.isfinite(curves.tongue))
    phones = np.array(curves.phones_at_frames())
    vowels = [t for t in curves.targets if t.phone == "a"]
    centres = [int(np.argmin(np.abs(curves.times - t.centre))) for t in vowels]
    tip = curves.tongue[:, TIP_H]
    assert tip[phones == "n"].max() > tip[centres].max() + 8.0, name  # the tip rises
    body = curves.tongue[:, BODY_H]
    assert body[centres].max() < -1.5, name  # the open vowels lower the body
    # never below the floor of the mouth (the spline would dip 7 mm under it: an overshoot)
    assert np.array_equal(floor_tongue(curves.tongue), curves.tongue), name
    assert tip.min() >= vowel_target("a")[TIP_H] - 1e-9, name


def test_curves_write_the_tongue(head):
    curves = compute_curves(utt_of("_ 150\na 150\nl 90\ni: 150\n_ 150\n"), head)
    lines = curves_csv(curves).splitlines()
    header = lines[0].split(",")
    assert header[-4:] == list(CHANNELS)
    assert header[3:9] == ["jaw1", "lips1", "lips2", "lips3", "jaw2", "lar1"]  # unchanged
    rows = np.array([[float(x) for x in line.split(",")[-4:]] for line in lines[1:]])
    assert np.allclose(rows, curves.tongue, atol=1e-4)
    doc = json.loads(curves_json(curves))
    assert doc["tongue_channels"] == list(CHANNELS) and doc["tongue_unit"] == "mm"
    assert np.allclose(doc["tongue"], curves.tongue, atol=1e-4)
    assert len(doc["alpha"][0]) == 6  # the parameters stay six


def test_tip_stays_inside_the_mouth(head):
    """Never above the ridge, never through the upper incisors unless between their edges."""
    rig = head.tongue_rig
    tip = rig.vertices[rig.reference[0]]
    texts = ["_ 100\na 120\nt 60\nl 70\ni: 120\nn 80\nS 90\na: 140\nz 80\n_ 150\n",
             "_ 100\nn 150\nl 150\nt 150\n_ 100\n"]
    for text in texts:
        curves = compute_curves(utt_of(text), head, kinematics=None)
        v = head.render_vertices(curves.channels(head))[:, tip]
        assert v[:, 1].max() <= rig.limit("tip_max_y") + 1e-9
        above = v[:, 1] > rig.limit("incisor_edge_y")
        assert np.all(v[above, 2] <= rig.limit("tip_max_z") + 1e-9)
        assert np.all(v[:, 2] <= rig.limit("dental_max_z") + 1e-9)
    # a held /n/ reaches the ridge: the contact stops the tip
    curves = compute_curves(utt_of("_ 100\nn 400\n_ 100\n"), head)
    v = head.render_vertices(curves.channels(head))[:, tip]
    assert v[:, 1].max() > rig.limit("tip_max_y") - 0.05


def test_neutral_tongue_without_a_rig(head, tmp_path):
    """No tongue data: the file has no tongue members, loads, and shows the jaw's tongue."""
    bare = dataclasses.replace(head, tongue_rig=None)
    assert not any(k.startswith("tongue") for k in model_to_arrays(bare))
    path = save_model(bare, tmp_path / "bare.npz")
    loaded = load_model_file(path)
    assert loaded.tongue_rig is None and loaded.n_channels == 6
    curves = compute_curves(utt_of("_ 150\na 150\nn 90\na 150\n_ 150\n"), loaded)
    assert curves.channels(loaded).shape == (curves.n_frames, 6)
    assert np.any(curves.tongue[:, TIP_H] > 10.0)  # the curves still say what the tip does
    # the rigged head with its tongue channels at zero is the bare head
    ch = curves.channels(head)
    ch[:, 6:] = 0.0
    assert np.allclose(head.render_vertices(ch), loaded.render_vertices(curves.alpha))
    # and the channels do move the rigged tongue, the tongue only
    moved = head.render_vertices(curves.channels(head)) - loaded.render_vertices(curves.alpha)
    changed = np.flatnonzero(np.abs(moved).max(axis=(0, 2)) > 1e-9)
    assert len(changed) and set(changed) <= set(head.tongue_rig.vertices.tolist())


def test_an_older_model_file_still_works(tmp_path):
    from festvis.render.animate import RenderOptions, render_still

    old = load_model_file(OLD_HEAD)
    assert old.tongue_rig is None
    curves = compute_curves(utt_of("_ 150\na 150\nl 90\na 150\n_ 150\n"), old)
    frame = render_still(old, curves.channels(old)[curves.n_frames // 2],
                         RenderOptions(size=(160, 120)))
    assert frame.shape == (120, 160, 3)


def test_rig_round_trip_and_partial_rig(head, tmp_path):
    path = save_model(head, tmp_path / "head.npz")
    again = load_model_file(path)
    for key in ("vertices", "basis", "reference", "limits"):
        assert np.array_equal(getattr(again.tongue_rig, key), getattr(head.tongue_rig, key))
    arrays = model_to_arrays(head)
    del arrays["tongue_limits"]
    from festvis.model.modelfile import model_from_arrays

    with pytest.raises(ModelError, match="tongue rig lacks tongue_limits"):
        model_from_arrays(arrays, tmp_path / "x.npz")
    arrays = model_to_arrays(head)
    arrays["tongue_vertices"] = arrays["tongue_vertices"] + 10**6
    with pytest.raises(ModelError, match="tongue_vertices"):
        model_from_arrays(arrays, tmp_path / "x.npz")


def test_arkit_tongue_out_only_for_a_dental(head):
    from festvis.export.arkit import ARKIT_NAMES, fit_arkit

    segs = [Segment("sil", 0.0, 0.2), Segment("TH", 0.2, 0.4), Segment("IH", 0.4, 0.55),
            Segment("N", 0.55, 0.7), Segment("sil", 0.7, 0.9)]
    utt = canonicalize(Utterance(segments=segs, phoneset="arpabet"), "arpabet")
    curves = compute_curves(utt, head)
    out = fit_arkit(head, curves.alpha, curves.times,
                    tongue=curves.tongue).weights[:, ARKIT_NAMES.index("tongueOut")]
    t = curves.times
    assert out[(t >= 0.2) & (t < 0.4)].max() > 0.05  # the tip past the teeth's edge
    assert out[(t >= 0.55) & (t < 0.7)].max() == 0.0  # /n/: behind the teeth
    assert np.all((out >= 0) & (out <= 1))
    none = fit_arkit(head, curves.alpha, curves.times).weights[:, ARKIT_NAMES.index("tongueOut")]
    assert not none.any()


def test_a_still_face_keeps_its_tongue_still(head):
    """Batch's audio-only control (``face = still``): no tongue moving behind still lips."""
    from festvis.batch.item import _still

    curves = compute_curves(utt_of("_ 150\na 150\nl 90\na 150\n_ 150\n"), head)
    assert np.abs(curves.tongue).max() > 10.0
    still = _still(curves, head)
    assert not np.abs(still.tongue).any()
    v = head.render_vertices(still.channels(head))
    assert np.allclose(v, v[0])


@pytest.mark.parametrize("name", available_models())
def test_tip_at_the_ridge_in_every_frame_of_t_d_n_l(head, name):
    """The tongue's closure norm: every video frame inside a t, d, n, l (or ts) has the tip
    at the ridge (within 0.1 mm), in the test phone files, for every model."""
    from festvis.model.tongue_rig import tip_ridge_gap_mm
    from festvis.readers import read

    seen = 0
    for f in ("guten_tag_wie_geht_es_ihnen.pho", "lampe.pho", "abend.pho", "stuhl.pho",
              "strumpf.pho"):
        utt = canonicalize(read(str(DATA / f)))
        curves = compute_curves(utt, head, coarticulation=name)
        gap = tip_ridge_gap_mm(curves.tongue, curves.alpha, head)
        for s in utt.segments:
            if s.phone in ("t", "d", "n", "l", "ts"):
                k = np.flatnonzero((curves.times >= s.start - 1e-9)
                                   & (curves.times < s.end - 1e-9))
                seen += len(k)
                assert np.all(gap[k] <= 0.1), (f, s.phone, s.start, gap[k])
    assert seen >= 10


def test_contact_hold_leaves_other_frames_alone(head):
    """Away from t d n l the hold changes nothing (an open vowel's tip stays below rest)."""
    from festvis.tongue import hold_contact

    curves = compute_curves(utt_of("_ 100\na: 300\nn 80\na: 300\n_ 100\n"), head)
    low = np.full((curves.n_frames, 4), -1.0)
    held = hold_contact(low, curves.alpha, curves.times, curves.utterance.segments, head)
    seg = next(s for s in curves.utterance.segments if s.phone == "n")
    far = (curves.times < seg.start - 0.05) | (curves.times > seg.end + 0.05)
    assert np.array_equal(held[far], low[far])
    inside = (curves.times >= seg.start) & (curves.times < seg.end)
    assert np.all(held[inside, 0] > 10.0)
