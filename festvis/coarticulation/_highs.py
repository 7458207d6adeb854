"""Small linear programmes solved by the HiGHS that SciPy ships, without linprog's overhead.

The kinematic limiter (:mod:`festvis.coarticulation.kinematics`) solves a few small
LPs (a few hundred variables) for every utterance of every model it limits: in every
curve, every render, every batch item and four times in every ``compare``.
:func:`scipy.optimize.linprog` spends about half of such a call on checking and
converting its inputs (sparse-matrix conversions, option validation, the marginals it
computes in Python); the solve itself is HiGHS. :func:`solve_lp` hands HiGHS the very
same model (the CSC matrix, bounds and options that ``linprog(method="highs")`` passes
it), so the solution is the same to the bit, at about half the cost.

SciPy does not export its HiGHS binding (``scipy.optimize._highspy._core``, present
since SciPy 1.15; see :func:`_binding` for how it is loaded without the 0.3 s of
``scipy.optimize``). Where it is missing or differs, :func:`solve_lp` falls back to
``linprog`` on the same LP; ``tests/test_kinematics_solver.py`` checks that both give
identical solutions, so a SciPy that changes the binding is caught by the tests, not
by the users.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class SparseLP:
    """``minimise cost @ x`` subject to ``A x <= upper`` and ``lower_x <= x <= upper_x``.

    Attributes
    ----------
    cost
        (N,) objective coefficients.
    indptr, indices, data
        ``A`` (M, N) in compressed sparse column form, row indices sorted within each
        column (as :class:`scipy.sparse.csc_array` holds it).
    upper
        (M,) right-hand sides of the ``<=`` rows.
    lower_x, upper_x
        (N,) variable bounds (``-inf``/``inf`` for none).
    """

    cost: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray
    upper: np.ndarray
    lower_x: np.ndarray
    upper_x: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of ``A``."""
        return len(self.upper), len(self.cost)


#: The binding's module name inside SciPy.
BINDING = "scipy.optimize._highspy._core"
_NEEDED = ("HighsLp", "_Highs", "HighsOptions", "MatrixFormat", "HighsModelStatus")


@lru_cache(maxsize=1)
def _binding():
    """SciPy's HiGHS binding, or ``None`` where this SciPy has none (then: linprog).

    Importing it the ordinary way runs ``scipy.optimize``'s ``__init__`` first, which
    imports most of SciPy's optimizers and ``scipy.special``: about 0.3 s of every
    ``festvis render``, ``say`` and batch worker, where the extension itself loads in
    10 ms. So it is loaded from its file under its own name (:func:`_load_alone`) and
    entered in ``sys.modules``, where a later ``import scipy.optimize`` finds and uses
    the same module (a test imports SciPy's optimizers after it and runs linprog).
    Where that fails, the ordinary import.
    """
    core = sys.modules.get(BINDING) or _load_alone()
    if core is None:
        try:
            from scipy.optimize._highspy import _core as core
        except ImportError:  # pragma: no cover - SciPy < 1.15
            return None
    return core if all(hasattr(core, name) for name in _NEEDED) else None


def _load_alone():
    """The binding's extension module, loaded from its file without its parent packages
    (``None`` if it is not there or does not load)."""
    import importlib.machinery
    import importlib.util

    try:
        import scipy
    except ImportError:  # pragma: no cover - scipy is a dependency
        return None
    folder = Path(scipy.__file__).parent / "optimize" / "_highspy"
    files = [folder / f"_core{suffix}" for suffix in importlib.machinery.EXTENSION_SUFFIXES]
    path = next((f for f in files if f.is_file()), None)
    if path is None:
        return None
    loader = importlib.machinery.ExtensionFileLoader(BINDING, str(path))
    spec = importlib.util.spec_from_file_location(BINDING, str(path), loader=loader)
    if spec is None:  # pragma: no cover - a file the machinery does not take
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[BINDING] = module
    try:
        loader.exec_module(module)
    except Exception:  # pragma: no cover - then the ordinary import
        sys.modules.pop(BINDING, None)
        return None
    return module


def solve_lp(lp: SparseLP, *, use_binding: bool = True) -> np.ndarray | None:
    """Solve ``lp``; return ``x`` (N,), or ``None`` if HiGHS finds no optimum
    (infeasible).

    ``use_binding=False`` takes :func:`scipy.optimize.linprog` (the reference the
    tests compare with).
    """
    core = _binding() if use_binding else None
    if core is None:
        return _solve_linprog(lp)
    return _solve_core(core, lp)


def _solve_core(core, lp: SparseLP) -> np.ndarray | None:
    """The model and options ``linprog(method="highs")`` gives HiGHS (SciPy 1.15-1.17:
    ``_linprog_highs`` with its defaults), passed straight to the binding."""
    rows, cols = lp.shape
    model = core.HighsLp()
    model.num_col_ = cols
    model.num_row_ = rows
    model.a_matrix_.num_col_ = cols
    model.a_matrix_.num_row_ = rows
    model.a_matrix_.format_ = core.MatrixFormat.kColwise
    model.col_cost_ = np.asarray(lp.cost, dtype=float)
    model.col_lower_ = np.asarray(lp.lower_x, dtype=float)
    model.col_upper_ = np.asarray(lp.upper_x, dtype=float)
    model.row_lower_ = np.full(rows, -np.inf)
    model.row_upper_ = np.asarray(lp.upper, dtype=float)
    model.a_matrix_.start_ = np.asarray(lp.indptr, dtype=np.int32)
    model.a_matrix_.index_ = np.asarray(lp.indices, dtype=np.int32)
    model.a_matrix_.value_ = np.asarray(lp.data, dtype=float)
    highs = core._Highs()
    options = core.HighsOptions()
    options.presolve = "on"
    options.highs_debug_level = 0  # kHighsDebugLevelNone
    options.log_to_console = False
    options.output_flag = False
    options.simplex_strategy = 1  # kSimplexStrategyDual
    highs.passOptions(options)
    highs.passModel(model)
    highs.run()
    if highs.getModelStatus() != core.HighsModelStatus.kOptimal:
        return None
    return np.array(highs.getSolution().col_value, dtype=float)


def _solve_linprog(lp: SparseLP) -> np.ndarray | None:
    from scipy.optimize import linprog
    from scipy.sparse import csc_array

    a_ub = csc_array((lp.data, lp.indices, lp.indptr), shape=lp.shape)
    bounds = np.column_stack([lp.lower_x, lp.upper_x])
    res = linprog(lp.cost, A_ub=a_ub, b_ub=lp.upper, bounds=bounds, method="highs")
    return np.asarray(res.x, dtype=float) if res.status == 0 else None


__all__ = ["SparseLP", "solve_lp"]
