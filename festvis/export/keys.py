"""Fewer animation keys with a stated error bound: drop frames that linear interpolation restores.

An exported animation keys the morph weights at every video frame by default. With a bound
``max_error_mm``, :func:`reduce_keys` keeps only the frames needed so that, at **every video
frame**, the head a viewer shows (weights interpolated linearly between the kept keys, as
glTF's ``LINEAR`` does) is within ``max_error_mm`` of festvis's own vertices. The error of a
weight difference ``d`` is exact, not estimated: the largest vertex displacement
``max_v |sum_c d_c basis_c[v]|`` over the render mesh, because the head is linear in its
weights. The kept frames are found by recursive splitting at the worst frame
(Ramer-Douglas-Peucker on the vertex error), so the bound holds by construction.
"""

from __future__ import annotations

import numpy as np


def interpolation_error_mm(times: np.ndarray, weights: np.ndarray, keep: np.ndarray,
                           basis_cm: np.ndarray) -> np.ndarray:
    """Per frame, the largest vertex distance (mm) between the kept-key animation and all frames.

    Parameters
    ----------
    times : (T,) frame times, s
    weights : (T, C) weights at every frame
    keep : sorted indices of the kept frames (first and last included)
    basis_cm : (C, V, 3) vertex displacement per unit weight, cm
    """
    interp = np.column_stack([np.interp(times, times[keep], weights[keep, c])
                              for c in range(weights.shape[1])])
    return _vertex_error_mm(interp - weights, basis_cm)


def _vertex_error_mm(delta: np.ndarray, basis_cm: np.ndarray) -> np.ndarray:
    flat = basis_cm.reshape(basis_cm.shape[0], -1)  # (C, 3V)
    out = np.empty(len(delta))
    for lo in range(0, len(delta), 256):  # bounded memory: 256 x 3V floats at a time
        d = delta[lo:lo + 256] @ flat
        out[lo:lo + 256] = np.sqrt((d.reshape(len(d), -1, 3) ** 2).sum(axis=2)).max(axis=1)
    return out * 10.0


def reduce_keys(times: np.ndarray, weights: np.ndarray, basis_cm: np.ndarray,
                max_error_mm: float) -> np.ndarray:
    """Indices of the frames to key so that every frame is within ``max_error_mm``.

    Returns
    -------
    ndarray of int
        Sorted frame indices, always including the first and the last frame.
    """
    times = np.asarray(times, dtype=float)
    weights = np.asarray(weights, dtype=float)
    n = len(times)
    if n <= 2:
        return np.arange(n)
    keep = {0, n - 1}
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        inner = np.arange(a + 1, b)
        u = (times[inner] - times[a]) / (times[b] - times[a])
        interp = (1 - u)[:, None] * weights[a] + u[:, None] * weights[b]
        err = _vertex_error_mm(interp - weights[inner], basis_cm)
        worst = int(np.argmax(err))
        if err[worst] > max_error_mm:
            k = int(inner[worst])
            keep.add(k)
            stack += [(a, k), (k, b)]
    return np.array(sorted(keep))
