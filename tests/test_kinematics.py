"""Human speeds: no built-in model moves the lips or the jaw faster than a person can.

At 100 frames/s, on every test sentence (the test phone files, espeak-ng's running
speech, Festival's kal voice) and for every built-in coarticulation model, the lip
aperture changes by at most 3 mm and the jaw opening by at most 2.5 mm in any 10 ms
step (the issue's bounds); festvis's own limits are tighter (2.5 and 2.0 mm, from
measured kinematics, see :mod:`festvis.coarticulation.kinematics`) and are checked
too, with the acceleration limits. The closure and contact tests of
``tests/test_closure.py`` run on the same limited curves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import require_tool

from festvis.coarticulation import BUILTIN
from festvis.coarticulation.kinematics import (
    DEFAULT_LIMITS,
    LIMITED_MEASURES,
    KinematicLimits,
    MeasureLimit,
    contact_frames,
    limit_kinematics,
    limit_sequence,
    signed_measures,
)
from festvis.curves import compute_curves
from festvis.errors import UsageError
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read

DATA = Path(__file__).parent / "data"
MODELS = sorted(BUILTIN)
ESPEAK = ["Mama baut eine Mauer", "Peter bringt Milch um acht", "Vier Affen fahren Wagen"]
FESTIVAL_TEXT = "Bob may pay me a bomb."
#: the issue's bounds per 10 ms step, mm
ISSUE_STEP = {"lip_aperture_mm": 3.0, "jaw_opening_mm": 2.5}
#: the non-linearity of width and jaw opening leaves this much (mm) of the goal
TOL = 0.05


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def sentences(tmp_path_factory):
    """name -> canonical utterance: every test sentence that can be made here."""
    from festvis.tts.espeak import synthesize

    out = {p.stem: canonicalize(read(p)) for p in sorted(DATA.glob("*.pho"))}
    tmp = tmp_path_factory.mktemp("motion")
    for i, text in enumerate(ESPEAK):
        utt, _ = synthesize(text, wav_out=tmp / f"{i}.wav")
        out[text] = canonicalize(utt, "espeak_de")
    return out


@pytest.fixture(scope="module")
def festival_utt(tmp_path_factory):
    require_tool("festival", "the kal voice's English running speech")
    from festvis.tts.festival import run_festival

    run = run_festival(FESTIVAL_TEXT, tmp_path_factory.mktemp("festival"), voice="kal_diphone")
    return canonicalize(run.utterance)


def check_limits(curves, model, name):
    meas = curves.measures()
    for key, bound in ISSUE_STEP.items():
        step = np.abs(np.diff(meas[key])).max()
        assert step <= bound, (name, curves.coarticulation, key, step)
    signed = signed_measures(model, curves.alpha)
    dt = 1.0 / curves.fps
    for j, key in enumerate(LIMITED_MEASURES):
        lim = KinematicLimits().get(key)
        vel = np.abs(np.diff(signed[:, j])) / dt
        acc = np.abs(np.diff(signed[:, j], 2)) / dt ** 2
        assert vel.max() <= lim.velocity + TOL / dt, (name, curves.coarticulation, key)
        assert acc.max() <= lim.acceleration + 2 * TOL / dt ** 2, (name, key)


@pytest.mark.parametrize("coarticulation", MODELS)
def test_no_model_moves_faster_than_a_person_on_any_test_sentence(model, sentences,
                                                                  coarticulation):
    assert len(sentences) >= 11
    for name, utt in sentences.items():
        check_limits(compute_curves(utt, model, coarticulation=coarticulation, fps=100.0),
                     model, name)


@pytest.mark.parametrize("coarticulation", MODELS)
def test_no_model_moves_faster_than_a_person_in_festival_speech(model, festival_utt,
                                                                coarticulation):
    check_limits(compute_curves(festival_utt, model, coarticulation=coarticulation,
                                fps=100.0), model, FESTIVAL_TEXT)


def test_the_raw_models_do_move_too_fast(model, sentences):
    """The limits are doing the work: without them the bounds are broken."""
    worst = 0.0
    for coarticulation in ("spline", "cohen-massaro"):
        for utt in sentences.values():
            c = compute_curves(utt, model, coarticulation=coarticulation, fps=100.0,
                               kinematics=None)
            worst = max(worst, np.abs(np.diff(c.measures()["lip_aperture_mm"])).max())
    assert worst > 3.5


def test_limits_change_only_the_frames_around_a_fast_movement(model, sentences):
    utt = sentences["abend"]
    raw = compute_curves(utt, model, coarticulation="spline", fps=100.0, kinematics=None)
    lim = compute_curves(utt, model, coarticulation="spline", fps=100.0)
    changed = np.abs(lim.alpha - raw.alpha).max(axis=1) > 1e-9
    assert 0 < changed.sum() < 0.6 * len(changed)
    # the closure of the b is kept exactly where the model made it
    k = contact_frames(raw.targets, raw.times)
    assert k.any() and np.allclose(lim.alpha[k], raw.alpha[k], atol=1e-6)


def test_limit_sequence_leaves_a_possible_movement_alone():
    t = np.arange(50) / 100.0
    x = 5.0 * np.sin(2 * np.pi * 2.0 * t)  # peak 63 mm/s, 790 mm/s²
    assert np.array_equal(limit_sequence(x, t, 250.0, 10_000.0), x)


def test_limit_sequence_turns_a_step_into_a_bounded_movement():
    t = np.arange(40) / 100.0
    x = np.where(t < 0.2, 0.0, 15.0)
    y = limit_sequence(x, t, 250.0, 10_000.0)
    assert np.abs(np.diff(y)).max() <= 2.5 + 1e-6
    assert np.abs(np.diff(y, 2)).max() <= 1.0 + 1e-6
    assert y[0] == pytest.approx(0.0) and y[-1] == pytest.approx(15.0)
    # no corner: the first step away from the plateau is at most one acceleration step
    moving = np.flatnonzero(np.abs(np.diff(y)) > 1e-6)
    assert abs(y[moving[0] + 1] - y[moving[0]]) <= 1.0 + 1e-6


def test_limit_sequence_keeps_heavy_frames():
    t = np.arange(40) / 100.0
    x = np.where(t < 0.2, 0.0, 15.0)
    w = np.where(t < 0.2, 1e4, 1.0)  # the closed part must stay closed
    y = limit_sequence(x, t, 250.0, 10_000.0, w)
    assert np.allclose(y[t < 0.2], 0.0, atol=1e-6)
    assert np.abs(np.diff(y)).max() <= 2.5 + 1e-6


def test_limit_sequence_other_frame_rates():
    for fps in (25.0, 30.0):
        t = np.arange(30) / fps
        x = np.where(t < 0.4, 0.0, 15.0)
        y = limit_sequence(x, t, 250.0, 10_000.0)
        assert np.abs(np.diff(y)).max() <= 250.0 / fps + 1e-6


def test_limit_kinematics_keeps_channels_the_measures_do_not_see(model):
    t = np.arange(30) / 100.0
    alpha = np.zeros((30, 6))
    alpha[15:, 0] = 2.5  # a jaw jump
    alpha[:, 5] = np.linspace(-1, 1, 30)  # the larynx moves, slowly
    out = limit_kinematics(alpha, t, model)
    assert not np.allclose(out[:, 0], alpha[:, 0])
    m = signed_measures(model, out)
    assert np.abs(np.diff(m[:, 3])).max() <= 2.0 + TOL


def test_default_limits_cover_the_four_measures_in_mm():
    assert {lim.measure for lim in DEFAULT_LIMITS} == set(LIMITED_MEASURES)
    for lim in DEFAULT_LIMITS:
        assert lim.velocity / 100.0 <= ISSUE_STEP.get(lim.measure, 3.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"measure": "nose_mm", "velocity": 1.0, "acceleration": 1.0}, "limits apply to"),
    ({"measure": "lip_aperture_mm", "velocity": 0.0, "acceleration": 1.0}, "velocity"),
    ({"measure": "lip_aperture_mm", "velocity": 1.0, "acceleration": float("nan")},
     "acceleration"),
])
def test_bad_limits(kwargs, message):
    with pytest.raises(UsageError, match=message):
        MeasureLimit(**kwargs)


def test_bad_limit_sets():
    with pytest.raises(UsageError, match="twice"):
        KinematicLimits(limits=(DEFAULT_LIMITS[0], DEFAULT_LIMITS[0]))
    with pytest.raises(UsageError, match="contact_weight"):
        KinematicLimits(contact_weight=0.5)


def test_signed_measures_agree_with_the_model_measures(model, sentences):
    from festvis.model import measure_alpha

    c = compute_curves(sentences["abend"], model, coarticulation="spline", fps=100.0)
    signed = signed_measures(model, c.alpha)
    meas = measure_alpha(model, c.alpha)
    assert np.allclose(np.maximum(signed[:, 0], 0.0), meas["lip_aperture_mm"], atol=1e-9)
    for j, key in enumerate(LIMITED_MEASURES[1:], start=1):
        assert np.allclose(signed[:, j], meas[key], atol=1e-9), key
    assert signed[:, 0].min() < 0  # the closure presses the lips together
