"""``festvis fit``: least squares over reference utterances recovers known parameters."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from festvis.cli import main
from festvis.coarticulation import get_model
from festvis.compare.paramsfile import dumps_params, load_params_file, write_params_file
from festvis.errors import InputError, UsageError
from festvis.fit import Group, ParameterSpace, fit_groups, make_groups, split_holdout

# Short real MBROLA German utterances (de1 and de6 voice test files); each has bilabials,
# and together they have labiodentals, rounded vowels, diphthongs and pauses.
PHO = ["mbrolav_de1_w5.pho", "mbrolav_de1_w8.pho", "mbrolav_de1_w9.pho", "mbrolav_de1_demo.pho",
       "mbrolav_de6_kennen.pho", "mbrolav_de1_w1.pho"]
# The "true" parameters the references are made with: the defaults, with the bilabials'
# dominance magnitudes scaled by 0.4 and the rounded vowels' anticipatory rates by 2.
TRUE_FACTORS = {"bilabial.a.*": 0.4, "rounded_vowel.theta_anticipatory.*": 2.0}


# ----------------------------------------------------------------- the driver, pure


def _space(values, lo=1e-3, hi=1e3):
    n = len(values)
    return ParameterSpace(tuple(f"p{i}" for i in range(n)), np.asarray(values, float),
                          np.full(n, lo), np.full(n, hi))


def test_fit_groups_recovers_a_decay_rate_and_amplitude():
    t = np.linspace(0, 1, 40)
    truth = np.array([2.5, 7.0])
    data = truth[0] * np.exp(-truth[1] * t)
    space = _space([1.0, 1.0])
    res = fit_groups(lambda x: x[0] * np.exp(-x[1] * t) - data, space,
                     make_groups(space))
    np.testing.assert_allclose(res.fitted, truth, rtol=1e-6)
    assert res.rms_fitted < 1e-8 < res.rms_initial and res.success
    assert res.log_scale == (True, True)  # positive bounds: fitted as log factors


def test_tied_group_keeps_ratios_and_fixed_entries_stay():
    t = np.linspace(0, 1, 30)
    space = _space([1.0, 2.0, 5.0])
    truth = np.array([3.0, 6.0, 5.0])  # entries 0, 1 scaled by 3 together; 2 untouched

    def res_fn(x):
        return np.concatenate([x[0] * t, x[1] * t**2, x[2] * t**3]) - np.concatenate(
            [truth[0] * t, truth[1] * t**2, truth[2] * t**3])

    groups = [Group("p0,p1", (0, 1))]
    res = fit_groups(res_fn, space, groups)
    np.testing.assert_allclose(res.fitted, truth, rtol=1e-6)
    assert res.steps[0] == pytest.approx(3.0)
    assert res.changed() == {"p0": (1.0, pytest.approx(3.0)), "p1": (2.0, pytest.approx(6.0))}


def test_fit_respects_bounds():
    space = _space([1.0], lo=0.5, hi=2.0)
    res = fit_groups(lambda x: np.array([x[0] - 10.0]), space, make_groups(space))
    assert res.fitted[0] == pytest.approx(2.0)


def test_make_groups_patterns_tie_and_errors():
    space = ParameterSpace(("bilabial.a.jaw1", "bilabial.a.lips1", "vowel.a.jaw1", "fixed"),
                           np.ones(4), np.array([0.1, 0.1, 0.1, 1.0]),
                           np.array([9.0, 9.0, 9.0, 1.0]))
    assert [g.indices for g in make_groups(space)] == [(0,), (1,), (2,)]  # "fixed" has no room
    assert [(g.name, g.indices) for g in make_groups(space, tie=True)] == [
        ("bilabial.a", (0, 1)), ("vowel.a", (2,))]
    assert [g.indices for g in make_groups(space, ["bilabial.*"], tie=True)] == [(0, 1)]
    with pytest.raises(UsageError, match="no fittable parameter matches 'nasal"):
        make_groups(space, ["nasal.*"])
    with pytest.raises(UsageError, match="must not overlap"):
        make_groups(space, ["bilabial.*", "*.jaw1"], tie=True)


def test_split_holdout_is_reproducible_and_keeps_training():
    names = [f"u{i}" for i in range(8)]
    train, held = split_holdout(names, 0.25, seed=3)
    assert len(held) == 2 and sorted(train + held) == list(range(8))
    assert split_holdout(list(reversed(names)), 0.25, seed=3)[1] == [7 - i for i in held][::-1]
    assert split_holdout(names[:1], 0.5) == ([0], [])
    assert split_holdout(names[:2], 0.9)[0] != []
    with pytest.raises(UsageError):
        split_holdout(names, 1.0)


# ----------------------------------------------------------------- parameter files


def test_parameter_file_round_trip_rebuilds_the_model(tmp_path):
    model = get_model("cohen-massaro")
    v = model.get_vector() * 1.5
    model.set_vector(v)
    path = write_params_file(tmp_path / "p.toml", "cohen-massaro", model.get_params(),
                             {"rmse_heldout_after": 0.1, "heldout": ["a"]}, ("a comment",))
    name, params = load_params_file(path)
    assert name == "cohen-massaro" and params["params"] == str(path)
    np.testing.assert_allclose(get_model(name, **params).get_vector(), v)
    # the same file is a coefficient table, as festvis curves --param params=FILE wants it
    np.testing.assert_allclose(get_model("cohen-massaro", params=str(path)).get_vector(), v)


def test_parameter_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('model = "cohen-massaro"\n[params\n')
    with pytest.raises(InputError, match=r"bad\.toml:2: invalid TOML"):
        load_params_file(bad)
    bad.write_text("[params]\ncutoff = 3\n")
    with pytest.raises(InputError, match="no 'model"):
        load_params_file(bad)
    text = dumps_params("spline", {"bc_type": "natural"})
    assert load_params_file_text(tmp_path, text) == ("spline", {"bc_type": "natural"})


def load_params_file_text(tmp_path, text):
    p = tmp_path / "x.toml"
    p.write_text(text)
    return load_params_file(p)


# ----------------------------------------------------------------- the command, real data


def _truth_model():
    model = get_model("cohen-massaro")
    space = ParameterSpace.of_model(model)
    v = space.values.copy()
    for pat, factor in TRUE_FACTORS.items():
        for i in space.match(pat):
            v[i] *= factor
    return model.set_vector(v)


@pytest.fixture(scope="module")
def refdir(tmp_path_factory, realdata):
    """Reference utterances made by `festvis curves` with the true parameters."""
    d = tmp_path_factory.mktemp("refs")
    truth = write_params_file(d.parent / "truth.toml", "cohen-massaro",
                              _truth_model().get_params())
    for name in PHO:
        stem = name.removeprefix("mbrolav_").removesuffix(".pho")
        shutil.copy(realdata / "pho" / name, d / f"{stem}.pho")
        rc = main(["-q", "curves", str(d / f"{stem}.pho"), "--coarticulation", "cohen-massaro",
                   "--param", f"params={truth}", "-o", str(d / f"{stem}.csv")])
        assert rc == 0
    return d


def _figures(out: str) -> dict[str, tuple[float, float]]:
    found = {}
    for which in ("train", "heldout"):
        m = re.search(rf"RMSE {which}\s+\(\d+ utt\.\): before ([\d.e+-]+)(?: mm)?, after "
                      r"([\d.e+-]+)",
                      out)
        if m:
            found[which] = (float(m.group(1)), float(m.group(2)))
    return found


def test_fit_recovers_known_parameters_and_lowers_heldout_error(refdir, tmp_path, capsys):
    out = tmp_path / "fitted.toml"
    # two of the four fitted groups were changed; the other two must stay at factor 1
    rc = main(["fit", str(refdir), "--coarticulation", "cohen-massaro", "--fit", "bilabial.a.*",
               "--fit", "rounded_vowel.theta_anticipatory.*", "--fit", "labiodental.a.*",
               "--fit", "alveolar.theta_carryover.*", "--tie", "--holdout", "0.34",
               "-o", str(out)])
    text = capsys.readouterr().out
    print(text)
    assert rc == 0
    figures = _figures(text)
    before, after = figures["heldout"]
    assert after < 0.05 * before, figures  # the fitted model is far closer on unseen data
    assert figures["train"][1] < 0.05 * figures["train"][0]
    name, params = load_params_file(out)
    fitted = get_model(name, **params)
    truth = _truth_model()
    np.testing.assert_allclose(fitted.get_vector(), truth.get_vector(), rtol=0.02)
    # the factors themselves, as reported
    expected = {**TRUE_FACTORS, "labiodental.a.*": 1.0, "alveolar.theta_carryover.*": 1.0}
    for pattern, factor in expected.items():
        m = re.search(re.escape(pattern) + r" \(6 entries\): x ([\d.e+-]+)", text)
        assert m and float(m.group(1)) == pytest.approx(factor, rel=0.02), pattern


def test_fit_single_entries_to_measures_only(refdir, tmp_path, capsys):
    # Measures (mm) only, as from a motion-capture recording: drop the parameter columns.
    d = tmp_path / "mm"
    d.mkdir()
    for csv in sorted(refdir.glob("*.csv")):
        lines = csv.read_text().splitlines()
        head = lines[0].split(",")
        keep = [k for k, h in enumerate(head) if h in ("time",) or h.endswith("_mm")]
        (d / csv.name).write_text("\n".join(",".join(row.split(",")[k] for k in keep)
                                            for row in lines) + "\n")
        shutil.copy(csv.with_suffix(".pho"), d / csv.with_suffix(".pho").name)
    out = tmp_path / "fitted.toml"
    # every entry on its own (12 variables), untied
    rc = main(["fit", str(d), "--fit", "bilabial.a.*,rounded_vowel.theta_anticipatory.*",
               "--holdout", "0.34", "-o", str(out)])
    text = capsys.readouterr().out
    print(text)
    assert rc == 0 and "compared: lip_aperture_mm" in text and " mm" in text
    assert "(12 variables" in text
    before, after = _figures(text)["heldout"]
    assert after < 0.01 * before
    _, params = load_params_file(out)
    fitted = ParameterSpace.of_model(get_model("cohen-massaro", **params))
    truth = ParameterSpace.of_model(_truth_model())
    np.testing.assert_allclose(fitted.values, truth.values, rtol=0.01)


def test_fitted_file_loads_into_compare(refdir, tmp_path, capsys):
    fitted = tmp_path / "fit.toml"
    assert main(["-q", "fit", str(refdir), "--fit", "bilabial.a.*", "--tie", "--holdout", "0",
                 "-o", str(fitted)]) == 0
    report = tmp_path / "rep"
    rc = main(["-q", "compare", str(refdir / "de1_w5.pho"), "--coarticulation",
               f"cohen-massaro,cohen-massaro@{fitted}", "--reference",
               str(refdir / "de1_w5.csv"), "--no-video", "-o", str(report)])
    assert rc == 0
    rows = [r.split(",") for r in (report / "agreement.csv").read_text().splitlines()[1:]]
    rmse = {}
    for model, _quantity, *_rest in rows:
        rmse.setdefault(model, []).append(float(_rest[2]))
    assert set(rmse) == {"cohen-massaro", "cohen-massaro@fit"}
    assert np.mean(rmse["cohen-massaro@fit"]) < np.mean(rmse["cohen-massaro"])


def test_fit_list_and_errors(refdir, tmp_path, capsys):
    assert main(["fit", str(refdir), "--list"]) == 0
    listing = capsys.readouterr().out
    assert "bilabial.a.lips1" in listing and "theta_anticipatory" in listing
    rc = main(["fit", str(refdir), "--fit", "nasal.*", "-o", str(tmp_path / "x.toml")])
    err = capsys.readouterr().err
    assert rc == 2 and "no fittable parameter matches 'nasal.*'" in err
    assert not (tmp_path / "x.toml").exists()
    lonely = tmp_path / "lonely.csv"
    lonely.write_text("time,jaw1\n0,0\n0.04,0\n")
    rc = main(["fit", str(lonely), "-o", str(tmp_path / "x.toml")])
    err = capsys.readouterr().err
    assert rc == 2 and "lonely.csv: no segmentation file lonely.*" in err
    rc = main(["fit", str(refdir), "--coarticulation", "spline", "-o", str(tmp_path / "x.toml")])
    assert rc == 2 and "no numeric parameters" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    # Regressions: --max-evals 0 was a scipy ValueError traceback; --fps 0 was taken as
    # "infer it" and -o p.xyz wrote a parameter file no command would read as one.
    (["--max-evals", "0"], "--max-evals: the limit on model evaluations must be at least 1"),
    (["--max-evals", "-3"], "--max-evals: .* not -3"),
    (["--fps", "0"], "--fps: frame rate must be more than 0"),
    (["--fps", "-25"], "--fps: frame rate must be more than 0"),
    (["-o", "OUT/params.xyz"], r"params\.xyz: the fitted parameters are written as a \.toml"),
])
def test_fit_option_errors_are_one_line(refdir, tmp_path, capsys, argv, message):
    out = ["-o", str(tmp_path / "p.toml")] if "-o" not in argv else []
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    assert main(["fit", str(refdir), *argv, *out]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert list(tmp_path.iterdir()) == []


def test_fit_without_output_is_a_usage_error(refdir, capsys):
    assert main(["fit", str(refdir)]) == 2
    assert "needs -o" in capsys.readouterr().err


def test_reference_names_segmentation(tmp_path, capsys, realdata):
    seg = tmp_path / "a.pho"
    shutil.copy(realdata / "pho" / PHO[0], seg)
    rc = main(["fit", str(seg), "-o", str(tmp_path / "x.toml")])
    assert rc == 2 and "no reference trajectory a.csv" in capsys.readouterr().err
    assert Path(seg).exists()


def test_fit_with_measurement_noise_reaches_the_noise_floor(refdir, tmp_path, capsys):
    # Gaussian noise (sd 0.05, about half the default model's error) on every parameter.
    rng = np.random.default_rng(1)
    sd = 0.05
    d = tmp_path / "noisy"
    d.mkdir()
    params = ("jaw1", "lips1", "lips2", "lips3", "jaw2", "lar1")
    for ref in sorted(refdir.glob("*.csv")):
        lines = ref.read_text().splitlines()
        head = lines[0].split(",")
        cols = [head.index(p) for p in params]
        out_lines = [lines[0]]
        for row in lines[1:]:
            cells = row.split(",")
            for k in cols:
                cells[k] = f"{float(cells[k]) + rng.normal(0, sd):.6f}"
            out_lines.append(",".join(cells))
        (d / ref.name).write_text("\n".join(out_lines) + "\n")
        shutil.copy(ref.with_suffix(".pho"), d / ref.with_suffix(".pho").name)
    rc = main(["fit", str(d), "--fit", "bilabial.a.*", "--fit",
               "rounded_vowel.theta_anticipatory.*", "--fit", "labiodental.a.*", "--tie",
               "--holdout", "0.34", "-o", str(tmp_path / "fit.toml")])
    text = capsys.readouterr().out
    print(text)
    assert rc == 0
    before, after = _figures(text)["heldout"]
    # down to about the noise, removing at least half of the error above it (the
    # rounding lead of the shown curves caps the anticipation, so the untrained
    # model starts closer to the truth than the raw dominance functions would)
    assert after < 1.2 * sd and before - after > 0.5 * (before - sd)
    for pattern, factor in {**TRUE_FACTORS, "labiodental.a.*": 1.0}.items():
        m = re.search(re.escape(pattern) + r" \(6 entries\): x ([\d.e+-]+)", text)
        assert m and float(m.group(1)) == pytest.approx(factor, rel=0.05), pattern
