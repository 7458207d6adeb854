"""Guided PCA (paper eqs. 1-7): the equations, the order, the known-factor subspace test."""

from __future__ import annotations

import numpy as np
import pytest

from festvis.errors import ModelError
from festvis.model.guided_pca import PARAMS, guided_pca

N, P = 60, 40


def _factor_corpus(noise: float = 0.0, seed: int = 1):
    """A corpus made of 6 known linear factors: data = mean + sum_i f_i B_i (+ noise)."""
    rng = np.random.default_rng(seed)
    mean = rng.normal(size=(P, 3))
    basis = rng.normal(size=(6, P, 3))
    factors = rng.normal(size=(N, 6)) * np.array([3.0, 2.0, 1.5, 1.0, 0.7, 0.5])
    data = mean + np.tensordot(factors, basis, axes=(1, 0))
    data += noise * rng.normal(size=data.shape)
    guides = [np.arange(0, 15), np.arange(10, 30), np.arange(10, 30), np.arange(10, 30),
              np.arange(0, 15), np.arange(30, 40)]
    return data, basis, factors, guides


def _principal_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Principal angles (rad) between the column spaces of a and b."""
    qa, _ = np.linalg.qr(a)
    qb, _ = np.linalg.qr(b)
    s = np.linalg.svd(qa.T @ qb, compute_uv=False)
    return np.arccos(np.clip(s, -1.0, 1.0))


def test_recovered_basis_spans_the_known_subspace():
    data, basis, _, guides = _factor_corpus()
    res = guided_pca(data, guides)
    angles = _principal_angles(res.basis.reshape(6, -1).T, basis.reshape(6, -1).T)
    assert np.max(angles) < 1e-6
    assert res.rms_error_mm.max() < 1e-6
    assert res.variance_explained.sum() == pytest.approx(1.0, abs=1e-9)


def test_recovered_basis_spans_the_known_subspace_with_noise():
    data, basis, _, guides = _factor_corpus(noise=0.01)
    res = guided_pca(data, guides)
    angles = _principal_angles(res.basis.reshape(6, -1).T, basis.reshape(6, -1).T)
    assert np.degrees(np.max(angles)) < 3.0
    assert res.variance_explained.sum() > 0.99


def test_equations_2_to_7_hold_step_by_step():
    data, _, _, guides = _factor_corpus(noise=0.05, seed=3)
    res = guided_pca(data, guides)
    flat = data.reshape(N, -1)
    resid = flat - flat.mean(axis=0)
    for i, idx in enumerate(guides):
        cols = (idx[:, None] * 3 + np.arange(3)).ravel()
        q = resid[:, cols] - resid[:, cols].mean(axis=0)
        cov = q.T @ q / N
        var_q = np.trace(cov)
        evals, evecs = np.linalg.eigh(cov)
        a = res.alpha[:, i]
        # eq. 2: alpha is the first PC score scaled by 1/sqrt(Var(q))
        expected = q @ evecs[:, -1] / np.sqrt(var_q)
        assert abs(abs(np.corrcoef(a, expected)[0, 1]) - 1) < 1e-9
        np.testing.assert_allclose(np.abs(a), np.abs(expected), atol=1e-9)
        assert a.mean() == pytest.approx(0.0, abs=1e-9)
        assert np.mean(a**2) == pytest.approx(evals[-1] / var_q, rel=1e-9)
        # eqs. 3-6: m_i is the least-squares slope of all points on alpha_i
        slope, *_ = np.linalg.lstsq(np.column_stack([np.ones(N), a]), resid, rcond=None)
        np.testing.assert_allclose(res.basis[i].ravel(), slope[1], atol=1e-9)
        np.testing.assert_allclose(slope[0], 0.0, atol=1e-9)  # eq. 5: intercept = mean
        # eq. 7: subtract the contribution before the next parameter
        resid = resid - np.outer(a, res.basis[i].ravel())
    np.testing.assert_allclose(res.mean, data.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(res.reconstruct() + resid.reshape(N, P, 3), data, atol=1e-9)


def test_each_parameter_follows_its_guide_group_in_order():
    """Factor A moves only the 'jaw' points, B only 'lips', C only 'larynx'."""
    rng = np.random.default_rng(5)
    groups = {"jaw": np.arange(0, 10), "lips": np.arange(10, 25), "larynx": np.arange(25, 40)}
    shapes = {g: np.zeros((P, 3)) for g in groups}
    for g, idx in groups.items():
        shapes[g][idx] = rng.normal(size=(len(idx), 3))
    f = rng.normal(size=(N, 3))
    data = (f[:, 0, None, None] * shapes["jaw"] + f[:, 1, None, None] * shapes["lips"]
            + f[:, 2, None, None] * shapes["larynx"] + 0.001 * rng.normal(size=(N, P, 3)))
    guides = [groups[g] for g in ("jaw", "lips", "lips", "lips", "jaw", "larynx")]
    res = guided_pca(data, guides)
    assert abs(np.corrcoef(res.alpha[:, 0], f[:, 0])[0, 1]) > 0.999   # jaw1
    # later parameters are decorrelated from earlier ones (eq. 6 regresses all points on
    # alpha_1, eq. 7 subtracts): lips1 is factor B less its part explained by jaw1
    fb = f[:, 1] - f[:, 1].mean()
    a0 = res.alpha[:, 0]
    fb_resid = fb - (fb @ a0) / (a0 @ a0) * a0
    assert abs(np.corrcoef(res.alpha[:, 1], fb_resid)[0, 1]) > 0.9999  # lips1
    assert abs(np.corrcoef(res.alpha[:, 1], f[:, 1])[0, 1]) > 0.99
    # lar1 likewise: factor C less its part explained by the five earlier parameters
    prev = res.alpha[:, :5]
    fc = f[:, 2] - f[:, 2].mean()
    fc_resid = fc - prev @ np.linalg.lstsq(prev, fc, rcond=None)[0]
    assert abs(np.corrcoef(res.alpha[:, 5], fc_resid)[0, 1]) > 0.9999  # lar1
    assert res.variance_explained.sum() > 0.999
    assert res.variance_explained[:2].sum() + res.variance_explained[5] > 0.95
    assert res.names == PARAMS


def test_sign_convention_follows_the_direction():
    data, _, _, guides = _factor_corpus(seed=9)
    up = guided_pca(data, guides, directions={"jaw1": (0, 1, 0)})
    down = guided_pca(data, guides, directions={"jaw1": (0, -1, 0)})
    np.testing.assert_allclose(up.alpha[:, 0], -down.alpha[:, 0], atol=1e-12)
    # positive alpha moves the guide points up on average for direction +y
    assert up.basis[0][guides[0], 1].sum() > 0


def test_bad_inputs_raise_model_errors():
    data, _, _, guides = _factor_corpus()
    with pytest.raises(ModelError, match="empty"):
        guided_pca(data, [np.array([], int), *guides[1:]])
    with pytest.raises(ModelError, match="out of range"):
        guided_pca(data, [np.array([0, P]), *guides[1:]])
    with pytest.raises(ModelError, match="at least 2"):
        guided_pca(data[:1], guides)
    still = data.copy()
    still[:, 30:40] = still[0, 30:40]
    with pytest.raises(ModelError, match=r"lar1.*do not move"):
        guided_pca(still, guides)
    with pytest.raises(ModelError, match=r"\(visemes, points, 3\)"):
        guided_pca(data[..., :2], guides)
