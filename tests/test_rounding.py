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

from festvis.cli import main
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
from festvis.errors import UsageError
from festvis.model import load_model
from festvis.phonesets import canonicalize, features
from festvis.readers import read
from festvis.resources import data_dir
from festvis.visemes import load_viseme_map

PAIRS = Path(__file__).parent / "data" / "pairs"
MINIMAL_PAIRS = [("stuhl", "stiel", "u:"), ("kuss", "kiss", "U"), ("tuer", "tier", "y:")]
MODELS = sorted(BUILTIN)
#: the kinematic limits turn the switch at the lead into a ramp of up to ~25 ms
RAMP_S = 0.025


@pytest.fixture(scope="module")
def model():
    return load_model()


def lead_ms(model, rounded, spread, vowel, coarticulation, lead, **options) -> float:
    """The measured lead (ms) of a pair; ``lead`` is compute_curves' ``rounding_lead``
    (``"map"``: the viseme map's, ``options`` may name the map)."""
    ur = canonicalize(read(PAIRS / f"{rounded}.pho"))
    us = canonicalize(read(PAIRS / f"{spread}.pho"))
    seg = next(s for s in ur.segments if s.phone == vowel)
    cr = compute_curves(ur, model, coarticulation=coarticulation, fps=100.0,
                        rounding_lead=lead, **options)
    cs = compute_curves(us, model, coarticulation=coarticulation, fps=100.0,
                        rounding_lead=lead, **options)
    return 1000.0 * rounding_lead(cr.times, cr.measures()["lip_protrusion_mm"],
                                  cs.measures()["lip_protrusion_mm"], seg.start)


def map_with_lead(tmp_path: Path, value: str | None, name: str = "lead") -> Path:
    """The default map with ``rounding_lead_ms = value`` (TOML text; None: no key)."""
    text = (data_dir("viseme_maps") / "default.toml").read_text(encoding="utf-8")
    assert text.count("\nrounding_lead_ms = 50\n") == 1
    line = "" if value is None else f"rounding_lead_ms = {value}\n"
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace("rounding_lead_ms = 50\n", line), encoding="utf-8")
    return path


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


# ---------------------------------------------- the lead as a setting of the viseme map

def test_the_shipped_maps_document_the_german_default(model, tmp_path):
    for name in ("default", "paper"):
        assert load_viseme_map(name).context.rounding_lead_ms == GERMAN_ROUNDING_LEAD_S * 1000
    # the map's 50 ms is what the library's default does, and a map without the key
    # gets the same German default
    by_map = lead_ms(model, "stuhl", "stiel", "u:", "cohen-massaro", "map")
    assert by_map == lead_ms(model, "stuhl", "stiel", "u:", "cohen-massaro",
                             GERMAN_ROUNDING_LEAD_S)
    no_key = map_with_lead(tmp_path, None)
    assert load_viseme_map(no_key).context.rounding_lead_ms is None
    assert lead_ms(model, "stuhl", "stiel", "u:", "cohen-massaro", "map",
                   viseme_map=no_key) == by_map
    assert 0.0 < by_map <= (GERMAN_ROUNDING_LEAD_S + RAMP_S) * 1000


@pytest.mark.parametrize("rounded, spread, vowel", MINIMAL_PAIRS)
def test_the_maps_rounding_lead_sets_the_measured_lead(model, tmp_path, rounded, spread,
                                                       vowel):
    maps = {"0": map_with_lead(tmp_path, "0", "zero"),
            "50": map_with_lead(tmp_path, "50", "fifty"),
            "120": map_with_lead(tmp_path, "120", "long"),
            '"off"': map_with_lead(tmp_path, '"off"', "off"),
            "inf": map_with_lead(tmp_path, "inf", "inf")}
    got = {v: lead_ms(model, rounded, spread, vowel, "cohen-massaro", "map", viseme_map=p)
           for v, p in maps.items()}
    own = lead_ms(model, rounded, spread, vowel, "cohen-massaro", None)
    print(f"\n{rounded}/{spread} (cohen-massaro): measured lead in ms per map "
          "rounding_lead_ms: " + ", ".join(f"{v} -> {ms:.0f}" for v, ms in got.items())
          + f"; rounding_lead=None -> {own:.0f}")
    for value in ("0", "50", "120"):
        assert float(value) <= got[value] <= float(value) + RAMP_S * 1000, value
    # 50 ms more lead than at 0 less the 20 ms the ramp may add at 0 (frames are 10 ms:
    # tuer/tier measures exactly 30 ms, so the float sum is compared with a tolerance)
    assert got["120"] > got["50"] + 50.0 > got["0"] + 80.0 - 1e-6
    assert got['"off"'] == got["inf"] == own > got["120"] + 40.0
    # an explicit rounding_lead overrides the map's
    assert lead_ms(model, rounded, spread, vowel, "cohen-massaro", GERMAN_ROUNDING_LEAD_S,
                   viseme_map=maps["120"]) == got["50"]


def _cli_lead_ms(tmp_path: Path, *options: str) -> float:
    out = {}
    for word in ("stuhl", "stiel"):
        path = tmp_path / f"{word}.csv"
        assert main(["-q", "curves", str(PAIRS / f"{word}.pho"), "--fps", "100",
                     "-o", str(path), *options]) == 0
        out[word] = np.genfromtxt(path, delimiter=",", names=True, dtype=None,
                                  encoding="utf-8")
    vowel = next(s for s in canonicalize(read(PAIRS / "stuhl.pho")).segments
                 if s.phone == "u:")
    return 1000.0 * rounding_lead(out["stuhl"]["time"], out["stuhl"]["lip_protrusion_mm"],
                                  out["stiel"]["lip_protrusion_mm"], vowel.start)


def test_the_rounding_lead_option_sets_the_measured_lead(tmp_path):
    default = _cli_lead_ms(tmp_path)
    long = _cli_lead_ms(tmp_path, "--rounding-lead", "120")
    off = _cli_lead_ms(tmp_path, "--rounding-lead", "off")
    # the option overrides the map's lead (here one that says 0 ms)
    zero_map = map_with_lead(tmp_path, "0", "zero")
    over = _cli_lead_ms(tmp_path, "--map", str(zero_map), "--rounding-lead", "120")
    print(f"\nstuhl/stiel via festvis curves: default {default:.0f} ms, --rounding-lead 120 "
          f"{long:.0f} ms, off {off:.0f} ms, a 0 ms map with --rounding-lead 120 {over:.0f} ms")
    assert 50.0 <= default <= (GERMAN_ROUNDING_LEAD_S + RAMP_S) * 1000
    assert 120.0 <= long <= 120.0 + RAMP_S * 1000 and long > default + 50.0
    assert off > long + 40.0
    assert over == long


@pytest.mark.parametrize("value", ["-5", "soon", "2000", "nan", "true"])
def test_a_bad_rounding_lead_option_is_a_one_line_error(tmp_path, capsys, value):
    out = tmp_path / "c.csv"
    for command in (["curves", str(PAIRS / "stuhl.pho"), "-o", str(out)],
                    ["compare", str(PAIRS / "stuhl.pho"), "-o", str(tmp_path / "cmp"),
                     "-q"]):
        assert main([*command, f"--rounding-lead={value}"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--rounding-lead" in err and repr(value) in err, err
    assert not out.exists() and not (tmp_path / "cmp").exists()


@pytest.mark.parametrize("value", ["-5", '"soon"', "2000", "nan", "true", "[50]"])
def test_a_bad_rounding_lead_in_a_map_is_a_one_line_error(tmp_path, capsys, value):
    bad = map_with_lead(tmp_path, value, "bad")
    out = tmp_path / "c.csv"
    assert main(["curves", str(PAIRS / "stuhl.pho"), "--map", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "context.rounding_lead_ms" in err and "bad.toml" in err, err
    assert not out.exists()


def test_a_misspelt_context_setting_is_an_error(tmp_path, capsys):
    bad = map_with_lead(tmp_path, "50\nrounding_lead = 50", "typo")
    assert main(["curves", str(PAIRS / "stuhl.pho"), "--map", str(bad),
                 "-o", str(tmp_path / "c.csv")]) == 2
    err = capsys.readouterr().err
    assert "unknown context setting 'rounding_lead'" in err and "typo.toml" in err


def test_every_curve_command_takes_the_rounding_lead(model, tmp_path):
    from festvis.cli import build_parser
    from festvis.commands._render import curves_from_args
    from festvis.options import CurveOptions

    pho = str(PAIRS / "stuhl.pho")
    parser = build_parser()
    for argv in (["render", pho], ["say", "Stuhl"], ["festival", "Stuhl"], ["player", pho],
                 ["export", pho], ["compare", pho], ["curves", pho]):
        args = parser.parse_args([*argv, "-o", str(tmp_path / "x"), "--rounding-lead", "120"])
        assert args.rounding_lead == "120", argv
    # render, say and festival compute their curves through curves_from_args
    args = parser.parse_args(["render", pho, "-o", "x.mp4", "--fps", "100",
                              "--rounding-lead", "120"])
    utt = canonicalize(read(PAIRS / "stuhl.pho"))
    shown = curves_from_args(utt, model, args).alpha
    assert np.array_equal(shown, compute_curves(utt, model, fps=100.0, rounding_lead=0.12).alpha)
    assert not np.array_equal(shown, compute_curves(utt, model, fps=100.0).alpha)
    # a batch manifest's cell names its column
    assert CurveOptions.from_row({"rounding_lead_ms": "off"}).rounding_lead_ms == float("inf")
    with pytest.raises(UsageError, match="column 'rounding_lead_ms': expected a number"):
        CurveOptions.from_row({"rounding_lead_ms": -1})
