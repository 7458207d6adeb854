"""German anticipatory rounding on minimal pairs: Stuhl/Stiel, Kuss/Kiss, Tür/Tier.

The two words of a pair share every segment and time but the vowel, so the rounded
word's lip protrusion departs from the unrounded word's exactly when its rounding
starts; the lead is that departure's distance before the vowel's onset (10 % of the
largest difference in the vowel, :func:`festvis.coarticulation.rounding.rounding_lead`).
The test prints the lead in ms for each pair and model (``pytest -s`` shows it): with
festvis's German default (rounding from at most 50 ms before the vowel, after
Moosmüller; see the module) and with each model's own anticipation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from festvis.coarticulation import BUILTIN
from festvis.coarticulation.rounding import (
    GERMAN_ROUNDING_LEAD_S,
    UNROUNDED,
    limit_rounding_lead,
    rounded_vowels,
    rounding_lead,
    unrounded,
)
from festvis.curves import compute_curves
from festvis.model import load_model
from festvis.phonesets import canonicalize, features
from festvis.readers import read

PAIRS = Path(__file__).parent / "data" / "pairs"
MINIMAL_PAIRS = [("stuhl", "stiel", "u:"), ("kuss", "kiss", "U"), ("tuer", "tier", "y:")]
MODELS = sorted(BUILTIN)
#: the kinematic limits turn the switch at the lead into a ramp of up to ~25 ms
RAMP_S = 0.025


@pytest.fixture(scope="module")
def model():
    return load_model()


def lead_ms(model, rounded, spread, vowel, coarticulation, lead) -> float:
    ur = canonicalize(read(PAIRS / f"{rounded}.pho"))
    us = canonicalize(read(PAIRS / f"{spread}.pho"))
    seg = next(s for s in ur.segments if s.phone == vowel)
    cr = compute_curves(ur, model, coarticulation=coarticulation, fps=100.0,
                        rounding_lead=lead)
    cs = compute_curves(us, model, coarticulation=coarticulation, fps=100.0,
                        rounding_lead=lead)
    return 1000.0 * rounding_lead(cr.times, cr.measures()["lip_protrusion_mm"],
                                  cs.measures()["lip_protrusion_mm"], seg.start)


def test_the_pairs_differ_only_in_the_vowel():
    for rounded, spread, vowel in MINIMAL_PAIRS:
        ur = canonicalize(read(PAIRS / f"{rounded}.pho"))
        us = canonicalize(read(PAIRS / f"{spread}.pho"))
        assert [(s.start, s.end) for s in ur.segments] == [(s.start, s.end) for s in us.segments]
        diff = [(a.phone, b.phone) for a, b in zip(ur.segments, us.segments, strict=True)
                if a.phone != b.phone]
        assert diff == [(vowel, UNROUNDED[vowel])]


@pytest.mark.parametrize("rounded, spread, vowel", MINIMAL_PAIRS)
def test_rounding_lead_on_minimal_pairs(model, rounded, spread, vowel):
    default, own = {}, {}
    for coart in MODELS:
        default[coart] = lead_ms(model, rounded, spread, vowel, coart, GERMAN_ROUNDING_LEAD_S)
        own[coart] = lead_ms(model, rounded, spread, vowel, coart, None)
    print(f"\n{rounded}/{spread}: rounding lead in ms (German default "
          f"{GERMAN_ROUNDING_LEAD_S * 1000:.0f} ms | the model's own)")
    for coart in MODELS:
        print(f"  {coart:14s} {default[coart]:6.0f} | {own[coart]:6.0f}")
    for coart in MODELS:
        # the rounding starts before the vowel, but no earlier than the default lead
        # plus the ramp the kinematic limits make of the switch
        assert 0.0 < default[coart] <= (GERMAN_ROUNDING_LEAD_S + RAMP_S) * 1000, coart
        # without the lead every model anticipates much further (Lubker-like)
        assert own[coart] > default[coart] + 40.0, coart


def test_a_longer_lead_rounds_earlier(model):
    short = lead_ms(model, "stuhl", "stiel", "u:", "cohen-massaro", 0.05)
    long = lead_ms(model, "stuhl", "stiel", "u:", "cohen-massaro", 0.15)
    assert long > short + 50.0


def test_the_rounded_vowels_of_the_canonical_set_have_counterparts():
    for phone, spread in UNROUNDED.items():
        f, g = features(phone), features(spread)
        assert f.kind == g.kind == "vowel" and f.rounded and not g.rounded
        assert f.long == g.long


def test_limit_rounding_lead_replaces_only_the_frames_before_the_lead():
    from festvis.segments import Segment

    segs = [Segment("_", 0.0, 0.2, phone="_"), Segment("t", 0.2, 0.3, phone="t"),
            Segment("u:", 0.3, 0.5, phone="u:")]
    assert rounded_vowels(segs) == [2]
    assert [s.phone for s in unrounded(segs, [2])] == ["_", "t", "i:"]
    t = np.arange(50) / 100.0
    alpha = np.ones((50, 6))
    other = np.zeros((50, 6))
    out = limit_rounding_lead(alpha, t, segs, lambda s, w: other[w], lead=0.05)
    assert np.all(out[t < 0.25 - 1e-9] == 0.0) and np.all(out[t >= 0.25 - 1e-9] == 1.0)
    assert np.array_equal(limit_rounding_lead(alpha, t, segs, lambda s, w: other[w],
                                              lead=float("inf")), alpha)


def test_rounding_lead_measure():
    t = np.arange(100) / 100.0
    spread = np.zeros(100)
    rounded = np.clip((t - 0.4) * 50.0, 0.0, 5.0)  # rises from 0.40 s to 0.50 s
    assert rounding_lead(t, rounded, spread, vowel_start=0.5) == pytest.approx(0.085, abs=0.01)
    assert np.isnan(rounding_lead(t, spread, spread, vowel_start=0.5))
