"""The kinematic limiter's LPs go to HiGHS directly and give linprog's solutions to the bit.

:func:`festvis.coarticulation.kinematics.window_lp` writes each window's LP in
compressed-column form and :func:`festvis.coarticulation._highs.solve_lp` passes it
to the HiGHS that SciPy ships, skipping :func:`scipy.optimize.linprog`'s input
handling. Here: the matrix is the one the limiter used to build with
``scipy.sparse.bmat`` (what linprog then gave HiGHS), and the solutions, on the
windows of real sentences and on random ones with pinned ends, equal linprog's
exactly, so no curve changes.
"""

from __future__ import annotations

import numpy as np
import pytest

from festvis.coarticulation import _highs
from festvis.coarticulation.kinematics import (
    DEFAULT_LIMITS,
    limit_sequence,
    window_lp,
)


def bmat_lp(x0, t, velocity, acceleration):
    """The window LP's matrix and right-hand side as the limiter built them before."""
    from scipy.sparse import bmat, csc_array, diags, identity

    n = len(x0)
    dt = np.diff(t)
    span = 0.5 * (dt[1:] + dt[:-1])
    eye = identity(n, format="csr")
    d1 = diags([-1.0 / dt, 1.0 / dt], [0, 1], shape=(n - 1, n), format="csr")
    blocks = [[eye, -eye], [-eye, -eye], [d1, None], [-d1, None]]
    rhs = [x0, -x0, np.full(n - 1, velocity), np.full(n - 1, velocity)]
    if n > 2:
        inv = 1.0 / dt
        d2 = diags([inv[:-1], -(inv[:-1] + inv[1:]), inv[1:]], [0, 1, 2], shape=(n - 2, n),
                   format="csr")
        blocks += [[d2, None], [-d2, None]]
        rhs += [acceleration * span, acceleration * span]
    return csc_array(bmat(blocks, format="csr")), np.concatenate(rhs)


def random_window(rng, n, *, uneven=False):
    """A jumpy sequence on a 100 frames/s grid (or an uneven one), contact weights."""
    step = 0.01 * (rng.uniform(0.3, 1.0, n - 1) if uneven else np.ones(n - 1))
    t = np.concatenate([[0.0], np.cumsum(step)])
    x = np.cumsum(rng.normal(0.0, 2.5, n)) + np.where(rng.random(n) < 0.1, 8.0, 0.0)
    w = np.where(rng.random(n) < 0.2, 1e4, 1.0)
    return x, t, w


@pytest.mark.parametrize("n", [2, 3, 7, 60, 151])
@pytest.mark.parametrize("uneven", [False, True])
def test_the_matrix_is_the_one_bmat_built(n, uneven):
    x, t, w = random_window(np.random.default_rng(n), n, uneven=uneven)
    lp = window_lp(x, t, 250.0, 10_000.0, w, pinned=[0, 1])
    ref, rhs = bmat_lp(x, t, 250.0, 10_000.0)
    ref.sort_indices()
    assert lp.shape == ref.shape
    assert np.array_equal(lp.indptr, ref.indptr)
    assert np.array_equal(lp.indices, ref.indices)
    assert np.array_equal(lp.data, ref.data)
    assert np.array_equal(lp.upper, rhs)
    assert np.array_equal(lp.cost, np.concatenate([np.zeros(n), w]))
    assert lp.lower_x[0] == lp.upper_x[0] == x[0] and lp.lower_x[1] == lp.upper_x[1] == x[1]
    assert np.all(np.isinf(lp.lower_x[2:n])) and np.all(lp.lower_x[n:] == 0.0)


def test_the_binding_is_there():
    """This SciPy has the binding: the fast path is the one that runs (not the fallback)."""
    assert _highs._binding() is not None


@pytest.mark.parametrize("seed", range(12))
def test_direct_highs_gives_linprogs_solution_to_the_bit(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 200))
    x, t, w = random_window(rng, n, uneven=seed % 3 == 0)
    lim = DEFAULT_LIMITS[seed % len(DEFAULT_LIMITS)]
    pins = [[], [0, 1], [n - 2, n - 1], [0, 1, n - 2, n - 1]][seed % 4]
    lp = window_lp(x, t, lim.velocity, lim.acceleration, w, pins)
    fast = _highs.solve_lp(lp)
    slow = _highs.solve_lp(lp, use_binding=False)
    if slow is None:  # pinned ends too far apart to be joined: both say so
        assert fast is None
    else:
        assert fast is not None and np.array_equal(fast, slow)
        # and it is a solution: within the limits, pins kept
        y = fast[:n]
        assert np.all(np.abs(np.diff(y)) <= lim.velocity * np.diff(t) + 1e-6)
        assert all(y[p] == x[p] for p in pins)


def test_infeasible_pins_give_none_on_both_paths():
    t = np.arange(6) / 100.0
    x = np.array([0.0, 0.0, 0.0, 0.0, 30.0, 30.0])  # 30 mm in 20 ms between pinned pairs
    lp = window_lp(x, t, 250.0, 10_000.0, np.ones(6), [0, 1, 4, 5])
    assert _highs.solve_lp(lp) is None
    assert _highs.solve_lp(lp, use_binding=False) is None


def test_limited_curves_are_those_of_linprog(monkeypatch):
    """Whole trajectories of real speech (espeak-ng, three models) through the limiter:
    the same alpha, bit for bit, with the binding and with linprog."""
    from festvis.coarticulation import get_model
    from festvis.coarticulation.poststeps import shown_trajectory
    from festvis.frames import frame_times
    from festvis.model import load_model
    from festvis.phonesets import canonicalize
    from festvis.tts.espeak import synthesize
    from festvis.visemes import load_viseme_map, select_targets

    model = load_model()
    vmap = load_viseme_map("default")
    utt, wav = synthesize("Papa malt im Bad eine bunte Blume für Mama.")
    wav.unlink()
    utt = canonicalize(utt)
    targets = select_targets(utt, vmap, 25.0, model)
    times = frame_times(utt.duration, 25.0)
    solved = []
    real = _highs.solve_lp

    def counting(lp, use_binding=True):
        solved.append(lp.shape)
        return real(lp, use_binding=use_binding)

    for name in ("cohen-massaro", "spline", "linear"):
        coart = get_model(name)
        monkeypatch.setattr(_highs, "solve_lp", counting)
        fast = shown_trajectory(coart, utt, targets, times, model, vmap, 25.0)
        monkeypatch.setattr(_highs, "solve_lp", lambda lp: real(lp, use_binding=False))
        slow = shown_trajectory(coart, utt, targets, times, model, vmap, 25.0)
        assert np.array_equal(fast, slow), name
    assert len(solved) >= 3  # the limiter did have work on this sentence


def test_limit_sequence_still_limits():
    """The public function on a step (as before the change): bounded, contacts kept."""
    t = np.arange(40) / 100.0
    x = np.where(t < 0.2, 0.0, 15.0)
    y = limit_sequence(x, t, 250.0, 10_000.0, np.where(t < 0.2, 1e4, 1.0))
    assert np.allclose(y[t < 0.2], 0.0, atol=1e-6)
    assert np.abs(np.diff(y)).max() <= 2.5 + 1e-6


def test_the_binding_loads_without_scipy_optimize_and_shares_with_it():
    """In a fresh interpreter the limiter solves without importing scipy.optimize (0.3 s
    of every render); importing SciPy's optimizers afterwards uses the same binding
    module, and linprog then gives the limiter's solutions."""
    import subprocess
    import sys

    code = """
import sys
import numpy as np
from festvis.coarticulation import _highs
from festvis.coarticulation.kinematics import limit_sequence, window_lp
t = np.arange(60) / 100.0
x = np.where(t < 0.3, 0.0, 12.0)
y = limit_sequence(x, t, 250.0, 10_000.0)
assert np.abs(np.diff(y)).max() <= 2.5 + 1e-6
print("optimize imported:", "scipy.optimize" in sys.modules)
core = sys.modules[_highs.BINDING]
import scipy.optimize
import scipy.optimize._highspy._core as again
from scipy.interpolate import CubicSpline  # imports scipy.optimize's solvers too
print("same module:", again is core)
lp = window_lp(x, t, 250.0, 10_000.0, np.ones(60), [0, 1])
print("same solution:", np.array_equal(_highs.solve_lp(lp), _highs.solve_lp(lp, use_binding=False)))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split("\n")[:3] == ["optimize imported: False", "same module: True",
                                           "same solution: True"]
