"""Coarticulation models over plain targets (festvis.coarticulation)."""

from __future__ import annotations

import hashlib
import textwrap
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from festvis.coarticulation import (
    BUILTIN,
    CoarticulationModel,
    available_models,
    get_model,
    keyframe_knots,
    register_model,
)
from festvis.coarticulation.cohen_massaro import CohenMassaroModel
from festvis.errors import InputError, UsageError
from festvis.segments import Segment, Utterance
from festvis.visemes import Target, load_viseme_map, n_frames, place_targets

MODELS = sorted(BUILTIN)
CONVEX = ["linear", "pchip", "cohen-massaro", "cosi", "ohman"]  # never leave the targets' range


def alpha_of(label: str) -> np.ndarray:
    """A fixed pseudo-random alpha per viseme label (the rest position is 0)."""
    if label == "_":
        return np.zeros(6)
    seed = int.from_bytes(hashlib.sha256(label.encode()).digest()[:4], "little")
    return np.random.default_rng(seed).normal(0.0, 1.0, 6)


def with_alpha(targets):
    return [replace(t, alpha=alpha_of(t.viseme)) for t in targets]


def utt_of(pairs) -> Utterance:
    segs, t = [], 0.0
    for ph, ms in pairs:
        d = ms / 1000
        segs.append(Segment(ph, t, t + d, phone=ph))
        t += d
    return Utterance(segs)


def frames(utt, fps):
    return np.arange(n_frames(utt.duration, fps)) / fps


GUTEN_TAG = [("_", 440), ("g", 80), ("u:", 240), ("t", 160), ("@", 120), ("n", 120),
             ("t", 120), ("a:", 280), ("k", 160), ("_", 480)]


# --------------------------------------------------------------------------- registry


def test_registry_lists_the_built_in_models():
    assert {"spline", "linear", "pchip", "cohen-massaro", "cosi", "ohman"} <= set(
        available_models())
    for name in MODELS:
        model = get_model(name)
        assert isinstance(model, CoarticulationModel) and model.name == name
        # equations (and, beyond the straight line, references) in every module's docstring
        import importlib

        doc = importlib.import_module(type(model).__module__).__doc__
        assert doc and "math::" in doc, name
        assert name == "linear" or "References" in doc, name


def test_unknown_model_or_setting_is_a_usage_error():
    with pytest.raises(UsageError, match=r"available: .*cohen-massaro"):
        get_model("no-such-model")
    with pytest.raises(UsageError, match="spline"):
        get_model("spline", nonsense=1)
    with pytest.raises(UsageError, match="bc_type"):
        get_model("spline", bc_type="wobbly")
    with pytest.raises(UsageError, match="cutoff"):
        get_model("cohen-massaro", cutoff=-1)


def test_params_roundtrip_like_scikit_learn():
    m = get_model("cohen-massaro", cutoff=9.0)
    p = m.get_params()
    assert p["cutoff"] == 9.0 and p["params"] == "cohen-massaro"
    clone = type(m)(**p)
    assert clone.get_params() == p
    assert m.set_params(cutoff=5.0) is m and m.cutoff == 5.0
    with pytest.raises(UsageError, match="no parameter"):
        m.set_params(theta=3)
    assert get_model("ohman", rise=0.2).get_params()["rise"] == 0.2


def test_register_model_at_runtime():
    class Constant(CoarticulationModel):
        name = "test-constant"

        def __init__(self, value: float = 0.0):
            self.value = value

        def _trajectory(self, segments, targets, times):
            return np.full((len(times), 6), self.value)

    register_model("test-constant", Constant)
    assert "test-constant" in available_models()
    out = get_model("test-constant", value=2.0).trajectory([], with_alpha(
        place_targets(utt_of(GUTEN_TAG), "paper", 25)), np.arange(3) / 25)
    assert np.all(out == 2.0)


def test_entry_point_plugin_is_found(tmp_path, monkeypatch):
    """A package that declares the entry point group is found without touching festvis."""
    (tmp_path / "festvis_testplugin.py").write_text(textwrap.dedent("""
        import numpy as np
        class FirstTarget:
            name = "test-first-target"
            def __init__(self, scale=1.0):
                self.scale = scale
            def get_params(self):
                return {"scale": self.scale}
            def trajectory(self, segments, targets, times):
                return np.tile(np.asarray(targets[0].alpha) * self.scale, (len(times), 1))
    """))
    dist = tmp_path / "festvis_testplugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: festvis-testplugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text("[festvis.coarticulation]\n"
                                           "test-first-target = festvis_testplugin:FirstTarget\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "test-first-target" in available_models()
    targets = with_alpha(place_targets(utt_of(GUTEN_TAG), "paper", 25))
    out = get_model("test-first-target", scale=2.0).trajectory([], targets, [0.0, 1.0])
    assert np.allclose(out, 2.0 * targets[0].alpha)


# --------------------------------------------------------------------------- the spline


@pytest.mark.parametrize("vmap", ["paper", "default"])
@pytest.mark.parametrize("bc", ["not-a-knot", "natural", "clamped"])
def test_spline_passes_exactly_through_its_key_frames(vmap, bc):
    utt = utt_of(GUTEN_TAG)
    targets = with_alpha(place_targets(utt, vmap, 25.0))
    model = get_model("spline", bc_type=bc)
    for t in targets:
        out = model.trajectory(utt.segments, targets, np.array(t.knots))
        assert np.allclose(out, t.alpha, atol=1e-12, rtol=0)
    if vmap == "paper":  # the paper's frames: every key frame is a video frame
        alpha = model.trajectory(utt.segments, targets, frames(utt, 25.0))
        for t in targets:
            for k in range(t.frames[0], t.frames[1] + 1):
                assert np.allclose(alpha[k], t.alpha, atol=1e-12, rtol=0)


def test_interpolators_hold_outside_the_key_frames():
    utt = utt_of([("a", 100), ("m", 80), ("u:", 200)])
    targets = with_alpha(place_targets(utt, "default", 25.0))
    x, y = keyframe_knots(targets)
    for name in ("spline", "linear", "pchip"):
        out = get_model(name).trajectory(utt.segments, targets, [-1.0, 0.0, x[0], x[-1], 5.0])
        assert np.allclose(out[0], y[0]) and np.allclose(out[-1], y[-1])


def test_coincident_key_frames_are_merged_by_their_mean():
    a = Target(time=0.1, viseme="a", phone="a", segment=0, role="vowel", alpha=np.ones(6))
    b = Target(time=0.1, viseme="i:", phone="i:", segment=1, role="vowel", alpha=np.zeros(6))
    c = Target(time=0.3, viseme="u:", phone="u:", segment=2, role="vowel", alpha=np.full(6, 2))
    x, y = keyframe_knots([a, b, c])
    assert list(x) == [0.1, 0.3] and np.allclose(y[0], 0.5)


# --------------------------------------------------------------------------- any utterance

VOWELS = ["a", "a:", "i:", "I", "u:", "U", "o:", "O", "y:", "9", "@", "6", "E", "e:", "2:"]
DIPHTHONGS = ["aI", "aU", "OY"]
CONSONANTS = ["p", "b", "m", "f", "v", "t", "d", "s", "z", "n", "l", "S", "Z", "C", "j", "k",
              "g", "N", "x", "R", "h", "?", "pf", "ts", "tS"]


def _phone_with_duration(ph):
    dur = st.integers(0, 20000) if ph == "_" else st.one_of(st.just(0), st.integers(1, 400))
    return st.tuples(st.just(ph), dur)


utterances = st.lists(
    st.sampled_from(["_", *VOWELS, *DIPHTHONGS, *CONSONANTS]).flatmap(_phone_with_duration),
    min_size=1, max_size=12)


def _looks_continuous(model, utt, targets, span, levels=4, n=400):
    """Zoom into the largest step between samples, ``levels`` times.

    At a jump the largest step stays the size of the jump however far one zooms;
    for a continuous curve it shrinks with the sampling interval (by about ``n``
    per level where the curve is smooth at that scale, even if it is steep).
    """
    lo, hi = -0.05, utt.duration + 0.05
    steps_seen = []
    for _ in range(levels):
        t = np.linspace(lo, hi, n)
        out = model.trajectory(utt.segments, targets, t)
        steps = np.abs(np.diff(out, axis=0)).max(axis=1)
        i = int(np.argmax(steps))
        steps_seen.append(float(steps[i]))
        lo, hi = t[i], t[i + 1]
    last, before = steps_seen[-1], steps_seen[-2]
    return last <= 1e-6 * span or last <= before / 20, steps_seen


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pairs=utterances, vmap=st.sampled_from(["paper", "default"]),
       fps=st.sampled_from([25.0, 100.0]))
def test_every_model_is_finite_and_continuous_for_any_utterance(pairs, vmap, fps):
    utt = utt_of(pairs)
    targets = with_alpha(place_targets(utt, vmap, fps))
    values = np.array([t.alpha for t in targets])
    lo, hi = values.min(axis=0), values.max(axis=0)
    span = float((hi - lo).max()) or 1.0
    times = frames(utt, fps)
    for name in MODELS:
        model = get_model(name)
        out = model.trajectory(utt.segments, targets, times)
        assert out.shape == (len(times), 6), name
        assert np.all(np.isfinite(out)), name
        if name in CONVEX:
            assert np.all(out >= lo - 1e-9) and np.all(out <= hi + 1e-9), name
        ok, steps = _looks_continuous(model, utt, targets, span)
        assert ok, (name, steps)


NAMED_CASES = {
    "one vowel": [("a:", 150)],
    "one consonant": [("m", 80)],
    "one diphthong": [("aI", 200)],
    "one glottal stop": [("?", 40)],
    "one pause": [("_", 500)],
    "zero-length pause": [("_", 0)],
    "empty": [],
    "zero-length phones": [("_", 200), ("a", 0), ("m", 0), ("p", 0), ("a", 100), ("_", 0)],
    "one-minute pause": [("_", 200), ("m", 80), ("a", 120), ("_", 60000), ("u:", 150),
                         ("_", 200)],
    "no pauses": [("S", 100), ("t", 60), ("R", 50), ("U", 90), ("m", 70), ("pf", 120)],
    "one very long consonant": [("_", 100), ("s", 5000), ("_", 100)],
}


@pytest.mark.parametrize("case", sorted(NAMED_CASES))
@pytest.mark.parametrize("vmap", ["paper", "default"])
def test_named_edge_cases_for_every_model(case, vmap):
    utt = utt_of(NAMED_CASES[case])
    for fps in (25.0, 100.0):
        targets = with_alpha(place_targets(utt, vmap, fps))
        values = np.array([t.alpha for t in targets])
        span = float(np.ptp(values, axis=0).max()) or 1.0
        times = frames(utt, fps)
        for name in MODELS:
            model = get_model(name)
            out = model.trajectory(utt.segments, targets, times)
            assert out.shape == (len(times), 6) and np.all(np.isfinite(out)), name
            if name in CONVEX:
                assert np.all(out >= values.min(axis=0) - 1e-9), name
                assert np.all(out <= values.max(axis=0) + 1e-9), name
            ok, steps = _looks_continuous(model, utt, targets, span)
            assert ok, (name, steps)


@settings(max_examples=30, deadline=None)
@given(pairs=utterances)
def test_cohen_massaro_stays_within_the_range_of_its_targets(pairs):
    utt = utt_of(pairs)
    targets = with_alpha(place_targets(utt, "default", 100.0))
    values = np.array([t.alpha for t in targets])
    t = np.linspace(-0.5, utt.duration + 0.5, 2000)
    out = get_model("cohen-massaro").trajectory(utt.segments, targets, t)
    assert np.all(out >= values.min(axis=0) - 1e-12)
    assert np.all(out <= values.max(axis=0) + 1e-12)


def test_times_in_any_order_give_the_same_values():
    utt = utt_of(GUTEN_TAG)
    targets = with_alpha(place_targets(utt, "default", 25.0))
    t = np.linspace(0, utt.duration, 50)
    perm = np.random.default_rng(1).permutation(50)
    for name in MODELS:
        m = get_model(name)
        assert np.allclose(m.trajectory(utt.segments, targets, t[perm]),
                           m.trajectory(utt.segments, targets, t)[perm])


# --------------------------------------------------------------------------- cohen-massaro


def _cm_targets(spec):
    """Targets for (viseme, role, part, time) tuples with alpha_of."""
    return [Target(time=t, viseme=v, phone=p, part=p, segment=i, role=r,
                   context=(v[0] if r == "consonant" else None), alpha=alpha_of(v))
            for i, (v, r, p, t) in enumerate(spec)]


def test_cohen_massaro_bilabial_dominates_the_lips_and_h_is_weak():
    model = get_model("cohen-massaro")
    for cons, lips_close in (("ama", True), ("aha", False)):
        part = cons[1]
        targets = _cm_targets([("a:", "vowel", "a:", 0.10), (cons, "consonant", part, 0.20),
                               ("a", "vowel", "a", 0.30)])
        out = model.trajectory([], targets, [0.20])[0]
        t_c, t_v = alpha_of(cons), 0.5 * (alpha_of("a:") + alpha_of("a"))
        lips = slice(1, 4)
        frac = np.abs(out[lips] - t_c[lips]) / np.abs(t_v[lips] - t_c[lips])
        if lips_close:
            assert frac.max() < 0.05  # within 5 % of the bilabial's lip target
        else:
            assert frac.min() > 0.6  # /h/ mostly takes its context's shape


def test_cohen_massaro_rounding_anticipates_across_consonants():
    # s t before u: (as in "Stuhl"), rest before: lips move towards u: before its onset
    targets = _cm_targets([("_", "pause", "_", 0.0), ("usu", "consonant", "s", 0.30),
                           ("utu", "consonant", "t", 0.40), ("u:", "vowel", "u:", 0.55)])
    targets[0] = replace(targets[0], alpha=np.zeros(6))
    vals = {v: alpha_of(v) for v in ("usu", "utu", "u:")}
    vals["usu"] = vals["utu"] = np.zeros(6)  # consonants with neutral lips
    targets = [replace(t, alpha=vals.get(t.viseme, t.alpha)) for t in targets]
    out = get_model("cohen-massaro").trajectory([], targets, [0.30, 0.40])
    # at the consonants the lip parameters are already well on the way to u:'s
    frac = out[:, 1:4] / alpha_of("u:")[1:4]
    assert np.all(frac[0] > 0.1) and np.all(frac[1] > frac[0])


def test_cohen_massaro_windows_are_cut_so_far_targets_do_not_matter():
    pairs = [("_", 300)] + [("m", 80), ("a", 120), ("t", 80), ("i:", 150)] * 30 + [("_", 300)]
    utt = utt_of(pairs)
    targets = with_alpha(place_targets(utt, "default", 100.0))
    times = frames(utt, 100.0)
    model = get_model("cohen-massaro")
    base = model.trajectory(utt.segments, targets, times)
    # change a target in the middle: only frames within its window (< 2 s) change
    k = len(targets) // 2
    changed = list(targets)
    changed[k] = replace(targets[k], alpha=targets[k].alpha + 5.0)
    diff = np.abs(model.trajectory(utt.segments, changed, times) - base).max(axis=1)
    moved = times[diff > 1e-9]
    assert moved.min() > targets[k].time - 2.0 and moved.max() < targets[k].end + 2.0
    assert times[0] < moved.min() and moved.max() < times[-1]
    # the cut changes the curve by far less than the targets' spread
    uncut = get_model("cohen-massaro", cutoff=40.0).trajectory(utt.segments, targets, times)
    assert np.abs(uncut - base).max() < 0.01 * np.ptp(np.array([t.alpha for t in targets]))


def test_cohen_massaro_parameter_vector_for_fitting():
    m = CohenMassaroModel()
    names, v = m.vector_names(), m.get_vector()
    lo, hi = m.vector_bounds()
    assert len(names) == len(v) == len(lo) == len(hi) == len(set(names))
    assert "bilabial.a.lips1" in names and "rounded_vowel.theta_anticipatory.lips3" in names
    assert np.all(lo <= v) and np.all(v <= hi)
    utt = utt_of([("_", 200), ("a", 100), ("m", 80), ("a", 120), ("_", 200)])
    targets = with_alpha(place_targets(utt, "default", 25.0))
    times = frames(utt, 25.0)
    before = m.trajectory(utt.segments, targets, times)
    w = v.copy()
    w[names.index("bilabial.a.lips1")] = 0.01
    m.set_vector(w)
    assert np.allclose(m.get_vector(), w)
    after = m.trajectory(utt.segments, targets, times)
    assert not np.allclose(after[:, 1], before[:, 1])  # lips1 changed
    assert np.allclose(after[:, 0], before[:, 0])  # jaw1 did not
    # the settings reproduce the fitted model
    clone = CohenMassaroModel(**m.get_params())
    assert np.allclose(clone.trajectory(utt.segments, targets, times), after)
    w[0] = -1.0
    with pytest.raises(UsageError, match="out of bounds"):
        m.set_vector(w)
    with pytest.raises(UsageError, match="entries"):
        m.set_vector(w[:5])


def test_cohen_massaro_parameters_from_a_file(tmp_path):
    from festvis.resources import data_dir

    src = (data_dir("viseme_maps") / "coarticulation" / "cohen-massaro.toml").read_text()
    path = tmp_path / "mine.toml"
    path.write_text(src.replace("[dominance.glottal]\na = 0.05", "[dominance.glottal]\na = 5.0"))
    strong = get_model("cohen-massaro", params=str(path))
    targets = _cm_targets([("a:", "vowel", "a:", 0.1), ("aha", "consonant", "h", 0.2),
                           ("a", "vowel", "a", 0.3)])
    out = strong.trajectory([], targets, [0.2])[0]
    assert np.allclose(out, alpha_of("aha"), atol=0.05 * np.ptp(alpha_of("aha")))
    path.write_text("[classes]\nvowel = ['a']\n")
    with pytest.raises(Exception, match=r"dominance\.vowel"):
        get_model("cohen-massaro", params=str(path))


def test_every_viseme_the_maps_call_for_has_a_class():
    """Each target of each map gets a class of its kind (vowels a vowel class, ...)."""
    vowel_classes = {"vowel", "rounded_vowel"}
    places = {"p": "bilabial", "b": "bilabial", "m": "bilabial", "f": "labiodental",
              "v": "labiodental", "t": "alveolar", "k": "velar", "h": "glottal"}
    for name in ("cohen-massaro", "cosi", "ohman"):
        model = get_model(name)
        checked = 0
        for vmap in ("paper", "default"):
            vm = load_viseme_map(vmap)
            for phone in vm.phones():
                utt = utt_of([("_", 100), ("a", 100), (phone, 100), ("a", 100), ("_", 100)])
                for t in place_targets(utt, vm, 25.0):
                    cls = model._table.class_of(t)
                    assert cls in model._table.order
                    if t.role in ("pause", "rest"):
                        assert cls == "pause", (name, t)
                    elif t.role == "consonant":
                        assert cls not in vowel_classes | {"pause"}, (name, t)
                        if t.part in places:
                            assert cls == places[t.part], (name, t)
                    else:  # vowels, long vowels, diphthong parts
                        assert cls in vowel_classes, (name, t)
                    checked += 1
        assert checked > 200, (name, checked)


def test_cohen_massaro_dominance_follows_the_exponent_c():
    """Cohen & Massaro's D = a exp(-theta |tau|^c), computed here by hand, for c != 1.

    Every shipped table has c = 1, so a model ignoring c passed every other test.
    Two targets (values 0 and 1) with different c: the mean is D1 / (D0 + D1).
    """
    from festvis.coarticulation.cohen_massaro import dominance_average

    times = np.array([0.05, 0.12, 0.2, 0.31, 0.4])
    t0 = t1 = np.array([0.1, 0.3])
    values = np.array([[0.0], [1.0]])
    a = np.array([[1.0], [0.8]])
    theta_ant = np.array([[20.0], [30.0]])
    theta_car = np.array([[10.0], [15.0]])
    c = np.array([[2.0], [0.7]])
    cutoff = 30.0  # tails cut far below anything compared here
    out = dominance_average(times, t0, t1, values, a, theta_ant, theta_car, c, cutoff)[:, 0]

    def dominance(k: int, t: float) -> float:
        tau = t - t0[k]
        theta = theta_ant[k, 0] if tau < 0 else theta_car[k, 0]
        return a[k, 0] * np.exp(-theta * abs(tau) ** c[k, 0])

    expected = [dominance(1, t) / (dominance(0, t) + dominance(1, t)) for t in times]
    assert out == pytest.approx(expected, abs=1e-9)
    ones = dominance_average(times, t0, t1, values, a, theta_ant, theta_car, np.ones_like(c),
                             cutoff)[:, 0]
    assert np.max(np.abs(ones - out)) > 0.1  # c changes the trajectory, visibly

    # With a cutoff that matters (eps = e^-3): D' = max(D - eps, 0), so each target's
    # reach ends where a e^(-theta |tau|^c) = eps, i.e. |tau| = (ln(a/eps)/theta)^(1/c).
    eps = np.exp(-3.0)
    t0 = t1 = np.array([0.3, 0.5])
    times = np.array([0.1, 0.2, 0.25, 0.35, 0.45, 0.55, 0.7])
    out = dominance_average(times, t0, t1, values, a, theta_ant, theta_car, c, 3.0)[:, 0]

    def cut(k: int, t: float) -> float:
        return max(dominance(k, t) - eps, 0.0)

    expected = [cut(1, t) / (cut(0, t) + cut(1, t)) for t in times]
    assert cut(1, 0.1) == 0.0 and cut(1, 0.7) == 0.0 and cut(0, 0.1) > 0.2  # cut tails
    assert out == pytest.approx(expected, abs=1e-9)


# --------------------------------------------------------------------------- cosi


def _cosi_table(resistance=None, shift=None):
    m = get_model("cosi")
    table = m._table.to_dict("coproduction")
    for entry in table["coproduction"].values():
        if resistance is not None:
            entry["resistance"] = [resistance] * 6
        if shift is not None:
            entry["shift"] = [shift] * 6
    return table


def test_cosi_without_shift_and_resistance_is_cohen_massaro():
    utt = utt_of(GUTEN_TAG)
    targets = with_alpha(place_targets(utt, "default", 100.0))
    times = frames(utt, 100.0)
    plain = get_model("cosi", params=_cosi_table(resistance=0.0, shift=0.0))
    cm = get_model("cohen-massaro")
    assert np.allclose(plain.trajectory(utt.segments, targets, times),
                       cm.trajectory(utt.segments, targets, times), atol=1e-12)


def test_cosi_resistance_and_shift():
    spec = [("a:", "vowel", "a:", 0.10), ("ama", "consonant", "m", 0.20),
            ("a", "vowel", "a", 0.30)]
    targets = _cm_targets(spec)
    table = _cosi_table(resistance=0.0)
    weak = {"a": 1.0, "theta_anticipatory": 40.0, "theta_carryover": 40.0, "c": 1.0,
            "shift": 0.0}
    table["coproduction"]["bilabial"].update(weak, resistance=0.0)
    no_res = get_model("cosi", params=table).trajectory([], targets, [0.2])[0]
    table["coproduction"]["bilabial"]["resistance"] = 0.95
    res = get_model("cosi", params=table).trajectory([], targets, [0.2])[0]
    goal = alpha_of("ama")
    assert np.all(np.abs(res - goal) < 0.2 * np.abs(no_res - goal))
    # a shift moves the curve in time: shifting every target by -50 ms (up to the
    # e^-L-weighted background, which is not shifted)
    shifted = get_model("cosi", params=_cosi_table(shift=-0.05))
    plain = get_model("cosi", params=_cosi_table(shift=0.0))
    a = shifted.trajectory([], targets, [0.15, 0.2])
    b = plain.trajectory([], targets, [0.2, 0.25])
    assert np.allclose(a, b, atol=1e-3) and not np.allclose(a, plain.trajectory(
        [], targets, [0.15, 0.2]), atol=1e-2)
    _lo, hi = shifted.vector_bounds()
    names = shifted.vector_names()
    assert hi[names.index("bilabial.resistance.lips1")] < 1.0


# --------------------------------------------------------------------------- ohman


def test_ohman_reaches_the_bilabial_lip_target_and_follows_the_vowels_elsewhere():
    targets = _cm_targets([("a:", "vowel", "a:", 0.10), ("ama", "consonant", "m", 0.25),
                           ("u:", "vowel", "u:", 0.40), ("utu", "consonant", "t", 0.55),
                           ("a", "vowel", "a", 0.70)])
    model = get_model("ohman")
    at_m, at_t = model.trajectory([], targets, [0.25, 0.55])
    assert np.allclose(at_m[1:4], alpha_of("ama")[1:4])  # w = 1 on the lips
    # /t/ leaves the lips free: they stay near the vowel track (w = 0.2)
    track = get_model("pchip").trajectory([], [t for t in targets if t.role != "consonant"],
                                          [0.55])[0]
    assert np.allclose(at_t[1:4], track[1:4] + 0.2 * (alpha_of("utu")[1:4] - track[1:4]))
    # the vowels are reached where no consonant gesture is active
    assert np.allclose(model.trajectory([], targets, [0.10])[0], alpha_of("a:"))


def test_ohman_parameter_vector():
    m = get_model("ohman")
    v = m.get_vector()
    assert len(v) == len(m.vector_names())
    lo, hi = m.vector_bounds()
    assert np.all(lo == 0) and np.all(hi == 1)
    m.set_vector(np.zeros_like(v))
    targets = _cm_targets([("a:", "vowel", "a:", 0.1), ("ama", "consonant", "m", 0.2),
                           ("a", "vowel", "a", 0.3)])
    pchip = get_model("pchip").trajectory([], [targets[0], targets[2]], [0.2])
    assert np.allclose(m.trajectory([], targets, [0.2]), pchip)
    # each weight alone out of [0, 1] is refused, on either side
    for k, bad in ((0, -0.01), (len(v) - 1, 1.01)):
        w = np.full_like(v, 0.5)
        w[k] = bad
        with pytest.raises(UsageError, match=r"within \[0, 1\]"):
            m.set_vector(w)


@pytest.mark.parametrize("value, problem", [
    ("[1.0, 1.0]", "two numbers for six parameters"),
    ("[1.0, 1.0, 1.0, 1.0, 1.0, nan]", "one of six is not a number"),
    ("inf", "one number, infinite"),
])
def test_a_coefficient_of_the_wrong_shape_or_not_finite_is_refused(tmp_path, value, problem):
    from festvis.resources import data_dir

    src = (data_dir("viseme_maps") / "coarticulation" / "ohman.toml").read_text()
    old = "[gesture.bilabial]\nw = [1.0, 1.0, 1.0, 1.0, 0.8, 0.3]"
    assert old in src
    path = tmp_path / "bad.toml"
    path.write_text(src.replace(old, f"[gesture.bilabial]\nw = {value}"))
    with pytest.raises(InputError, match=r"\[gesture\.bilabial\] w must be one number or 6"):
        get_model("ohman", params=str(path))


def test_param_items_are_json_or_text_and_malformed_ones_are_refused():
    from festvis.coarticulation import parse_params

    assert parse_params(["cutoff=9", "bc_type=natural", " k =[1, 2]"]) == {
        "cutoff": 9, "bc_type": "natural", "k": [1, 2]}
    for bad in ("noequals", "=3"):
        with pytest.raises(UsageError, match="expected KEY=VALUE"):
            parse_params([bad])
