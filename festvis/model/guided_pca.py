"""Guided PCA: the articulatory parameters of a viseme corpus (paper section 2.2, eqs. 1-7).

The corpus is ``N`` visemes of ``P`` points in 3D. Each parameter is found in turn, in the
order jaw1, lips1, lips2, lips3, jaw2, lar1 (Elisei et al. 2001), from a *guide* subset of the
points (the jaw points for jaw1 and jaw2, the lip points for lips1-3, the larynx points for
lar1):

1. ``q`` is the guide subset of the current residual data ``p_i`` (``p_1`` is the data).
2. ``alpha_i = e^T (q - q_mean) / sqrt(Var(q))`` (eq. 2), with ``e`` the eigenvector of the
   covariance of ``q`` with the largest eigenvalue ``lambda`` and ``Var(q)`` the total variance
   of ``q`` (the trace of its covariance, i.e. the mean squared distance of ``q`` from its mean).
3. ``m_i`` is the least-squares regression of *all* points on ``alpha_i`` (eqs. 3-6):
   ``m_i = Var(q) / (N lambda) * sum_k alpha_ik p_ik``; the intercept is the mean (eq. 5).
4. ``p_{i+1} = p_i - m_i alpha_i`` (eq. 7).

The model is ``p = p_mean + M alpha`` (eq. 1). Covariances use ``1/N`` as in eqs. 5-6, which
makes eq. 6 exactly the least-squares slope. The sign of each eigenvector is fixed so that the
parameter's direction is reproducible (see :func:`guided_pca`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..parameters import PARAMS  # the six parameters, in the order they are extracted


@dataclass(frozen=True)
class GuidedPCAResult:
    """What guided PCA finds in a corpus.

    Attributes
    ----------
    mean : ndarray (P, 3)
        Mean shape ``p_mean`` in the corpus units (cm).
    basis : ndarray (K, P, 3)
        The predictors ``m_1 .. m_K`` (columns of ``M``), cm per unit of alpha.
    alpha : ndarray (N, K)
        The parameters of every corpus viseme (eq. 2), dimensionless.
    variance_explained : ndarray (K,)
        Fraction of the corpus's total variance (all points) removed by each parameter.
    rms_error_mm : ndarray (N,)
        Per viseme, the RMS over points of the 3D distance between the corpus shape and its
        reconstruction ``p_mean + M alpha``, in mm (assuming the corpus is in cm).
    max_error_mm : ndarray (N,)
        Per viseme, the largest point distance of that reconstruction, in mm.
    eigenvalue_share : ndarray (K,)
        ``lambda / Var(q)``: the share of its guide subset's residual variance that the first
        principal component carries.
    names : tuple[str, ...]
        The parameter names.
    """

    mean: np.ndarray
    basis: np.ndarray
    alpha: np.ndarray
    variance_explained: np.ndarray
    rms_error_mm: np.ndarray
    max_error_mm: np.ndarray
    eigenvalue_share: np.ndarray
    names: tuple[str, ...]

    def reconstruct(self, alpha: np.ndarray | None = None) -> np.ndarray:
        """Return ``p_mean + M alpha`` as (..., P, 3); default: every corpus viseme."""
        a = self.alpha if alpha is None else np.asarray(alpha, dtype=float)
        return self.mean + np.tensordot(a, self.basis, axes=(-1, 0))


def _fix_sign(e: np.ndarray, direction: np.ndarray | None) -> np.ndarray:
    """Orient eigenvector ``e`` (Q*3,) reproducibly.

    With ``direction`` (3,) the mean displacement of the guide points along it is made
    positive; without one (or when that is ~0), the largest-magnitude component is made positive.
    """
    if direction is not None:
        s = float((e.reshape(-1, 3) @ np.asarray(direction, dtype=float)).sum())
        if abs(s) > 1e-9 * max(1.0, float(np.abs(e).sum())):
            return e if s > 0 else -e
    k = int(np.argmax(np.abs(e)))
    return e if e[k] >= 0 else -e


def _checked_corpus(data: np.ndarray, guides: Sequence[np.ndarray],
                    names: Sequence[str]) -> np.ndarray:
    """``data`` as float64 (N, P, 3), refused unless N >= 2 and one guide per name."""
    data = np.asarray(data, dtype=np.float64)
    if data.ndim != 3 or data.shape[2] != 3:
        raise ModelError(f"corpus data must be (visemes, points, 3), got shape {data.shape}")
    n = data.shape[0]
    if n < 2:
        raise ModelError(f"guided PCA needs at least 2 visemes, got {n}")
    if len(guides) != len(names):
        raise ModelError(f"{len(names)} parameter names but {len(guides)} guide subsets")
    return data


def _guide_columns(name: str, idx: np.ndarray, p: int) -> np.ndarray:
    """The columns (x, y, z of each point) of a guide subset in the flattened (N, P*3) data.

    Raises
    ------
    ModelError
        If the subset is empty or names a point outside 0..p-1.
    """
    idx = np.asarray(idx, dtype=np.int64).ravel()
    if idx.size == 0:
        raise ModelError(f"parameter {name}: its guide point group is empty")
    if idx.min() < 0 or idx.max() >= p:
        raise ModelError(f"parameter {name}: guide point index out of range 0..{p - 1}")
    return (idx[:, None] * 3 + np.arange(3)[None, :]).ravel()


def guided_pca(
    data: np.ndarray,
    guides: Sequence[np.ndarray],
    *,
    names: Sequence[str] = PARAMS,
    directions: Mapping[str, Sequence[float]] | None = None,
) -> GuidedPCAResult:
    """Run guided PCA (paper eqs. 1-7) on a corpus.

    Parameters
    ----------
    data : ndarray (N, P, 3)
        The corpus: N visemes of P points, coordinates in cm.
    guides : sequence of index arrays
        For each parameter, the indices of the points of its guide subset ``q_i``.
    names : sequence of str
        The parameter names (default :data:`PARAMS`); same length as ``guides``.
    directions : mapping name -> (3,), optional
        Sign convention: positive alpha moves the guide points, on average, along this
        direction (e.g. ``(0, -1, 0)`` for jaw1: positive = jaw lowered).

    Returns
    -------
    GuidedPCAResult

    Raises
    ------
    ModelError
        If the corpus has fewer than two visemes, a guide subset is empty or out of range, or a
        guide subset has no variance left to explain.
    """
    data = _checked_corpus(data, guides, names)
    n, p, _ = data.shape
    directions = dict(directions or {})
    flat = data.reshape(n, p * 3)
    mean = flat.mean(axis=0)
    resid = flat - mean  # p_i - p_mean; the mean of the residual stays p_mean (sum alpha = 0)
    total_var = float((resid**2).sum() / n)
    k_params = len(names)
    basis = np.zeros((k_params, p * 3))
    alpha = np.zeros((n, k_params))
    var_expl = np.zeros(k_params)
    share = np.zeros(k_params)
    for i, (name, idx) in enumerate(zip(names, guides, strict=True)):
        q = resid[:, _guide_columns(name, idx, p)]
        q = q - q.mean(axis=0)
        cov = q.T @ q / n
        var_q = float(np.trace(cov))
        if var_q <= 1e-20:
            raise ModelError(f"parameter {name}: its guide points do not move in the corpus")
        evals, evecs = np.linalg.eigh(cov)
        lam = float(evals[-1])
        e = _fix_sign(evecs[:, -1], directions.get(name))
        a = q @ e / np.sqrt(var_q)  # eq. 2
        # eqs. 3-6: least-squares slope of all points on alpha (intercept = mean, eq. 5)
        m = var_q / (n * lam) * (a @ resid)
        before = float((resid**2).sum())
        resid = resid - np.outer(a, m)  # eq. 7
        after = float((resid**2).sum())
        basis[i] = m
        alpha[:, i] = a
        var_expl[i] = (before - after) / n / total_var if total_var > 0 else 0.0
        share[i] = lam / var_q
    err = np.linalg.norm(resid.reshape(n, p, 3), axis=2) * 10.0  # cm -> mm
    return GuidedPCAResult(
        mean=mean.reshape(p, 3),
        basis=basis.reshape(k_params, p, 3),
        alpha=alpha,
        variance_explained=var_expl,
        rms_error_mm=np.sqrt((err**2).mean(axis=1)),
        max_error_mm=err.max(axis=1),
        eigenvalue_share=share,
        names=tuple(names),
    )
