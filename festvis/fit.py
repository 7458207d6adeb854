"""Fitting a coarticulation model's parameters to reference trajectories.

Trainable articulatory control models are fitted to measured trajectories by
least squares over many utterances; this module does that for any
coarticulation model that exposes its parameters as a flat vector with names
and bounds (:meth:`~festvis.coarticulation.base.CoarticulationModel.get_vector`,
``vector_names``, ``vector_bounds``, ``set_vector``), such as Cohen-Massaro's
dominance magnitudes, rates and exponents per phone class and parameter.

Three layers, each a plain function of arrays:

:class:`ParameterSpace`
    the model's vector, names and bounds;
:class:`Group` / :func:`make_groups`
    which entries are fitted, each group by one variable: an untied group is a
    single entry, a tied group moves all its entries together (by a common
    factor for positive parameters, which keeps the ratios between them, e.g.
    the six dominance magnitudes of the bilabials);
:func:`fit_groups`
    bounded least squares (:func:`scipy.optimize.least_squares`, trust-region
    reflective, finite-difference Jacobian) over the group variables, on a log
    scale for parameters whose bounds are positive (rates and magnitudes span
    orders of magnitude);

and :class:`TrajectoryProblem`, which makes the residuals from reference
utterances: the model's trajectory at each reference frame minus the
reference, for the reference's parameters (or measures, in mm), stacked over
the utterances.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import UsageError
from .frames import infer_fps
from .options import ReadOptions
from .parameters import PARAMS  # (the last component of tied group names is dropped if one)


@dataclass(frozen=True)
class ParameterSpace:
    """A model's parameters as a flat vector.

    Attributes
    ----------
    names
        (n,) parameter names (``"bilabial.a.lips1"`` ...).
    values
        (n,) current values.
    lower, upper
        (n,) bounds; ``lower == upper`` fixes a parameter.
    """

    names: tuple[str, ...]
    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.names)
        for arr in (self.values, self.lower, self.upper):
            if np.shape(arr) != (n,):
                raise ValueError("values and bounds must have one entry per parameter name")

    @classmethod
    def of_model(cls, model: Any) -> ParameterSpace:
        """The space of a coarticulation model (its flat vector interface)."""
        names = tuple(model.vector_names())
        lo, hi = model.vector_bounds()
        return cls(names, np.asarray(model.get_vector(), float), np.asarray(lo, float),
                   np.asarray(hi, float))

    def free(self) -> list[int]:
        """Indices of the entries with room between their bounds."""
        return [i for i in range(len(self.names)) if self.upper[i] > self.lower[i]]

    def match(self, pattern: str) -> list[int]:
        """Indices of the free entries whose name matches the glob ``pattern``.

        Raises
        ------
        UsageError
            If nothing matches (the message lists a few names).
        """
        hits = [i for i in self.free() if fnmatch.fnmatchcase(self.names[i], pattern)]
        if not hits:
            names = [self.names[i] for i in self.free()]
            shown = ", ".join(names[:8]) + (f", ... ({len(names)} in all)" if len(names) > 8
                                            else "")
            raise UsageError(f"no fittable parameter matches {pattern!r}; parameters: "
                             + (shown or "none"))
        return hits


@dataclass(frozen=True)
class Group:
    """Entries of the vector that one fit variable moves.

    Attributes
    ----------
    name
        For reports: the entry's name, or the pattern / stem for a tied group.
    indices
        Indices into the full vector.
    """

    name: str
    indices: tuple[int, ...]


def _stem(name: str) -> str:
    head, _, last = name.rpartition(".")
    return head if head and last in PARAMS else name


def make_groups(space: ParameterSpace, patterns: Sequence[str] | None = None, *,
                tie: bool = False) -> list[Group]:
    """Choose what to fit.

    Parameters
    ----------
    patterns
        Glob patterns over the entry names; None or empty: every free entry.
    tie
        False: one variable per entry. True: one variable per pattern (all the entries
        it matches move together); without patterns, one per name stem (the name
        without its final ``.<parameter>``, e.g. ``bilabial.a``).

    Raises
    ------
    UsageError
        For a pattern matching nothing, or an entry in two tied groups.
    """
    hit_lists = ([(p, space.match(p)) for p in patterns] if patterns
                 else [("*", space.free())])
    groups: list[Group] = []
    taken: dict[int, str] = {}
    for pat, hits in hit_lists:
        if tie and patterns:
            for i in hits:
                if i in taken:
                    raise UsageError(f"{space.names[i]} is matched by both {taken[i]!r} and "
                                     f"{pat!r}; tied groups must not overlap")
                taken[i] = pat
            groups.append(Group(pat, tuple(hits)))
        elif tie:
            stems: dict[str, list[int]] = {}
            for i in hits:
                stems.setdefault(_stem(space.names[i]), []).append(i)
            groups += [Group(s, tuple(ix)) for s, ix in stems.items()]
        else:
            for i in hits:
                if i not in taken:
                    taken[i] = pat
                    groups.append(Group(space.names[i], (i,)))
    return groups


@dataclass(frozen=True)
class FitResult:
    """The outcome of :func:`fit_groups`.

    Attributes
    ----------
    names
        Names of all entries of the vector.
    groups
        The fitted groups.
    log_scale
        Per group: whether it was fitted as a log factor (else an additive offset).
    steps
        Per group: the fitted factor (log scale) or offset (linear) from the start.
    initial, fitted
        Full vectors before and after.
    rms_initial, rms_fitted
        RMS of the residuals before and after (the training error), in their unit.
    nfev
        Residual evaluations used.
    success, message
        The optimiser's verdict.
    """

    names: tuple[str, ...]
    groups: tuple[Group, ...]
    log_scale: tuple[bool, ...]
    steps: tuple[float, ...]
    initial: np.ndarray
    fitted: np.ndarray
    rms_initial: float
    rms_fitted: float
    nfev: int
    success: bool
    message: str

    def changed(self) -> dict[str, tuple[float, float]]:
        """Entries the fit moved: name -> (before, after)."""
        idx = sorted({i for g in self.groups for i in g.indices})
        return {self.names[i]: (float(self.initial[i]), float(self.fitted[i])) for i in idx}


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(r**2))) if r.size else float("nan")


@dataclass(frozen=True)
class _Mapping:
    space: ParameterSpace
    groups: tuple[Group, ...]
    base: np.ndarray
    log: tuple[bool, ...]

    def full(self, z: np.ndarray) -> np.ndarray:
        x = self.base.copy()
        for g, lg, zg in zip(self.groups, self.log, z, strict=True):
            ix = list(g.indices)
            x[ix] = self.base[ix] * math.exp(zg) if lg else self.base[ix] + zg
        return np.clip(x, self.space.lower, self.space.upper)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for g, lg in zip(self.groups, self.log, strict=True):
            ix = list(g.indices)
            b, L, U = self.base[ix], self.space.lower[ix], self.space.upper[ix]
            if lg:
                lo.append(float(np.max(np.log(L / b))))
                hi.append(float(np.min(np.log(U / b))))
            else:
                lo.append(float(np.max(L - b)))
                hi.append(float(np.min(U - b)))
        return np.array(lo), np.array(hi)


def fit_groups(residuals: Callable[[np.ndarray], np.ndarray], space: ParameterSpace,
               groups: Sequence[Group], *, start: np.ndarray | None = None,
               max_nfev: int | None = None, tol: float = 1e-10) -> FitResult:
    """Minimise the sum of squared ``residuals(x)`` over the groups' variables.

    Parameters
    ----------
    residuals
        Full vector (n,) -> residuals (m,), of the same length for every vector.
    space
        The entries, their bounds and (unless ``start``) the starting values.
    groups
        What to fit (:func:`make_groups`).
    start
        Starting vector (default ``space.values``); clipped into the bounds.
    max_nfev
        Limit on residual evaluations (default: scipy's, 100 per variable).
    tol
        ``ftol``, ``xtol`` and ``gtol`` of the optimiser.

    Notes
    -----
    A group whose entries all have positive lower bounds and positive starting
    values is fitted as a common log factor ``x = x0 * exp(z)``; any other as a
    common offset ``x = x0 + z``. Each variable's bounds are the tightest its
    entries allow. Variables are scaled by the Jacobian's column norms
    (``x_scale="jac"``).
    """
    from scipy.optimize import least_squares

    base = np.clip(np.asarray(space.values if start is None else start, dtype=float),
                   space.lower, space.upper)
    logs = tuple(bool(np.all(space.lower[list(g.indices)] > 0)
                      and np.all(base[list(g.indices)] > 0)) for g in groups)
    mapping = _Mapping(space, tuple(groups), base, logs)
    r0 = np.asarray(residuals(base), dtype=float)
    if not groups:
        return FitResult(space.names, (), (), (), base, base.copy(), _rms(r0), _rms(r0), 1,
                         True, "nothing to fit")
    lo, hi = mapping.bounds()
    z0 = np.zeros(len(groups))
    if np.any(lo >= hi):
        bad = [g.name for g, a, b in zip(groups, lo, hi, strict=True) if a >= b]
        raise UsageError("no room to fit " + ", ".join(bad) + " within the bounds")
    res = least_squares(lambda z: np.asarray(residuals(mapping.full(z)), dtype=float), z0,
                        bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=max_nfev,
                        ftol=tol, xtol=tol, gtol=tol)
    fitted = mapping.full(res.x)
    return FitResult(space.names, tuple(groups), logs,
                     tuple(float(math.exp(z)) if lg else float(z)
                           for z, lg in zip(res.x, logs, strict=True)),
                     base, fitted, _rms(r0), _rms(np.asarray(res.fun)), int(res.nfev),
                     bool(res.success), str(res.message))


# --------------------------------------------------------------------------- references


@dataclass(frozen=True)
class RefUtterance:
    """One reference utterance, ready for fitting.

    Attributes
    ----------
    name
        For reports.
    segments
        The canonical segments.
    targets
        Its key frames with alpha (:func:`festvis.visemes.select_targets`).
    times
        (T,) reference frame times within the utterance, s.
    values
        (T, Q) reference values of the problem's quantities.
    viseme_map, rate
        The map and frame rate the key frames were placed with (the post-steps of
        :func:`festvis.coarticulation.poststeps.shown_trajectory` place those of
        the unrounded counterpart words the same way).
    """

    name: str
    segments: list
    targets: list
    times: np.ndarray
    values: np.ndarray
    viseme_map: Any = "default"
    rate: float = 25.0


@dataclass
class TrajectoryProblem:
    """Least-squares residuals of a coarticulation model against reference utterances.

    Attributes
    ----------
    model
        The coarticulation model (its vector is set for each evaluation).
    utterances
        The reference utterances (a training or a held-out set).
    quantities
        The compared columns: parameters (``jaw1`` ...) or measures (``..._mm``).
    head
        The articulatory head, needed when the quantities are measures.
    """

    model: Any
    utterances: list[RefUtterance]
    quantities: tuple[str, ...]
    head: Any = None
    _columns: list[int] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if all(q in PARAMS for q in self.quantities):
            self._columns = [PARAMS.index(q) for q in self.quantities]
        elif any(q in PARAMS for q in self.quantities):
            raise ValueError("fit either parameters or measures, not both")
        elif self.head is None:
            raise ValueError("fitting measures needs the articulatory head")

    @property
    def unit(self) -> str:
        """Unit of the residuals: ``"mm"`` for measures, ``""`` for parameters."""
        return "" if self._columns else "mm"

    def predict(self, x: np.ndarray, utt: RefUtterance) -> np.ndarray:
        """The model's (T, Q) values at the reference frames for vector ``x``."""
        self.model.set_vector(x)
        alpha = self._trajectory(utt)
        if self._columns:
            return alpha[:, self._columns]
        from .model.measures import measure_alpha

        m = measure_alpha(self.head, alpha)
        return np.stack([m[q] for q in self.quantities], axis=1)

    def _trajectory(self, utt: RefUtterance) -> np.ndarray:
        """The model's alpha at the reference frames as festvis shows it (rounding
        lead and kinematic limits, :func:`~festvis.coarticulation.poststeps.shown_trajectory`)
        when the head is known, so that the fit is to the curves festvis shows."""
        if self.head is None:
            return self.model.trajectory(utt.segments, utt.targets, utt.times)
        from .coarticulation.poststeps import shown_trajectory
        from .segments import Utterance

        return shown_trajectory(self.model, Utterance(segments=list(utt.segments)),
                                utt.targets, utt.times, self.head, utt.viseme_map, utt.rate)

    def residuals(self, x: np.ndarray, utterances: Sequence[RefUtterance] | None = None
                  ) -> np.ndarray:
        """Model minus reference, flattened and stacked over the utterances."""
        utts = self.utterances if utterances is None else utterances
        parts = [(self.predict(x, u) - u.values).ravel() for u in utts]
        return np.concatenate(parts) if parts else np.zeros(0)

    def rmse(self, x: np.ndarray, utterances: Sequence[RefUtterance] | None = None) -> float:
        """RMS error over all frames and quantities of the utterances."""
        return _rms(self.residuals(x, utterances))

    def rmse_per_quantity(self, x: np.ndarray, utterances: Sequence[RefUtterance] | None = None
                          ) -> dict[str, float]:
        """RMS error of each quantity over the utterances."""
        utts = self.utterances if utterances is None else utterances
        if not utts:
            return {q: float("nan") for q in self.quantities}
        d = np.concatenate([self.predict(x, u) - u.values for u in utts], axis=0)
        return {q: float(np.sqrt(np.mean(d[:, k] ** 2))) for k, q in enumerate(self.quantities)}


def split_holdout(names: Sequence[str], fraction: float, *, seed: int = 0
                  ) -> tuple[list[int], list[int]]:
    """Split utterances into training and held-out sets, reproducibly.

    Parameters
    ----------
    names
        The utterances' names (their order does not matter: they are sorted first).
    fraction
        Share of utterances to hold out, 0 <= fraction < 1; at least one is held out
        when ``fraction > 0`` and there are two or more utterances; at least one is
        always kept for training.
    seed
        Seed of the permutation.

    Returns
    -------
    (train, heldout)
        Index lists into ``names``, each sorted.
    """
    n = len(names)
    if not 0 <= fraction < 1:
        raise UsageError(f"the held-out fraction must be in [0, 1), not {fraction}")
    if n == 0:
        return [], []
    order = sorted(range(n), key=lambda i: names[i])
    perm = np.random.default_rng(seed).permutation(n)
    shuffled = [order[k] for k in perm]
    k = 0 if fraction == 0 or n < 2 else min(n - 1, max(1, math.floor(fraction * n + 0.5)))
    return sorted(shuffled[k:]), sorted(shuffled[:k])


# ------------------------------------------------------------------ fitting a reference set


def initial_model(name: str, params_file: str | None = None,
                  param_items: Sequence[str] = ()) -> Any:
    """The coarticulation model to start from: defaults, a parameter file, ``KEY=VALUE`` items.

    Raises
    ------
    UsageError
        For an unknown model, a parameter file of another model, a malformed item, or
        a model without numeric parameters.
    """
    from .coarticulation import get_model, parse_params
    from .compare.paramsfile import load_params_file

    params: dict[str, Any] = {}
    if params_file:
        file_model, params = load_params_file(params_file)
        if file_model != name:
            raise UsageError(f"{params_file} holds parameters of {file_model!r}, not {name!r}")
    params.update(parse_params(list(param_items)))
    model = get_model(name, **params)
    if not callable(getattr(model, "vector_names", None)) or not model.vector_names():
        raise UsageError(f"coarticulation model {name!r} has no numeric parameters to fit")
    return model


def list_parameters(model: Any) -> str:
    """The model's fittable vector as a table: name, value, lower and upper bound."""
    space = ParameterSpace.of_model(model)
    width = max(len(n) for n in space.names)
    lines = [f"{'parameter':<{width}}  {'value':>10}  {'lower':>10}  {'upper':>10}"]
    for n, v, lo, hi in zip(space.names, space.values, space.lower, space.upper, strict=True):
        lines.append(f"{n:<{width}}  {v:>10.4g}  {lo:>10.4g}  {hi:>10.4g}")
    return "\n".join(lines) + "\n"


def _choose_quantities(refs: Sequence[Any], fit_to: str) -> tuple[str, ...]:
    from .compare.reference import MEASURES

    common_p = [p for p in PARAMS if all(p in r.columns for r in refs)]
    common_m = [m for m in MEASURES if all(m in r.columns for r in refs)]
    if fit_to == "parameters" or (fit_to == "auto" and common_p):
        if not common_p:
            raise UsageError("--fit-to parameters: the references share no parameter column")
        return tuple(common_p)
    if not common_m:
        raise UsageError("the references share no measure column"
                         + ("" if fit_to == "measures" else " and no parameter column"))
    return tuple(common_m)


def load_reference_utterances(paths: Sequence[str], *, read_options: ReadOptions | None = None,
                              viseme_map: str = "default", fps: float | None = None,
                              head: Any = None, fit_to: str = "auto"
                              ) -> tuple[list[RefUtterance], tuple[str, ...], list[str]]:
    """Read reference pairs into :class:`RefUtterance` objects.

    Returns
    -------
    (utterances, quantities, notes)
        The utterances in name order, the compared columns, and notes (frames outside
        the utterance that were left out ...).
    """
    from .api import read
    from .compare.reference import read_reference
    from .compare.refset import find_pairs
    from .errors import InputError
    from .visemes import load_viseme_map, select_targets

    pairs = find_pairs(paths)
    vmap = load_viseme_map(viseme_map)
    refs = [read_reference(p.reference) for p in pairs]
    quantities = _choose_quantities(refs, fit_to)
    out, notes = [], []
    for pair, ref in zip(pairs, refs, strict=True):
        utt = read(pair.segmentation, options=read_options)
        rate = fps or infer_fps(ref.times) or 25.0
        targets = select_targets(utt, vmap, rate, head)
        inside = (ref.times >= -1e-9) & (ref.times <= utt.duration + 1e-9)
        if not inside.any():
            raise InputError(f"no reference frame lies within the utterance (0 .. "
                             f"{utt.duration:.3f} s of {pair.segmentation.name})",
                             file=pair.reference)
        if not inside.all():
            notes.append(f"{pair.name}: {int((~inside).sum())} reference frames outside the "
                         "utterance left out")
        values = np.stack([ref.columns[q][inside] for q in quantities], axis=1)
        out.append(RefUtterance(pair.name, list(utt.segments), targets, ref.times[inside],
                                values, vmap, rate))
    return out, quantities, notes


@dataclass
class FitOutcome:
    """A finished fit: the fitted model, the figures, and how to write them.

    Attributes
    ----------
    model_name
        Registry name of the coarticulation model.
    model
        The model with the fitted vector set.
    result
        The optimiser's :class:`FitResult`.
    quantities, unit
        What was compared, and its unit.
    train, heldout
        Names of the training and held-out utterances.
    rmse
        ``{"train": (before, after), "heldout": (before, after)}``.
    per_quantity
        Held-out RMSE per quantity: name -> (before, after); training if nothing is
        held out.
    notes
        Notes from reading the references.
    """

    model_name: str
    model: Any
    result: FitResult
    quantities: tuple[str, ...]
    unit: str
    train: list[str]
    heldout: list[str]
    rmse: dict[str, tuple[float, float]]
    per_quantity: dict[str, tuple[float, float]]
    notes: list[str] = field(default_factory=list)

    def fit_info(self) -> dict[str, Any]:
        """The ``[fit]`` table of the parameter file."""
        nan = float("nan")
        tr, ho = self.rmse["train"], self.rmse.get("heldout", (nan, nan))
        return {
            "compared": list(self.quantities),
            "unit": self.unit,
            "train": self.train,
            "heldout": self.heldout,
            "rmse_train_before": tr[0], "rmse_train_after": tr[1],
            "rmse_heldout_before": ho[0], "rmse_heldout_after": ho[1],
            "fitted": [g.name for g in self.result.groups],
            "factors": list(self.result.steps),
            "log_scale": list(self.result.log_scale),
            "evaluations": self.result.nfev,
            "converged": self.result.success,
        }

    def write(self, path: str) -> None:
        """Write the parameter file (the model's settings plus ``[fit]``)."""
        from .compare.paramsfile import write_params_file

        write_params_file(path, self.model_name, self.model.get_params(), self.fit_info(),
                          comments=("written by festvis fit; load with festvis compare "
                                    f"--models {self.model_name}@FILE or festvis curves "
                                    "--param params=FILE",))


def fit_references(paths: Sequence[str], model: Any, *, patterns: Sequence[str] = (),
                   tie: bool = False, fit_to: str = "auto", holdout: float = 0.25,
                   seed: int = 0, max_evals: int | None = None, fps: float | None = None,
                   viseme_map: str = "default", head_path: str | None = None,
                   read_options: ReadOptions | None = None, quiet: bool = True) -> FitOutcome:
    """Fit ``model`` to the reference utterances at ``paths`` (see :func:`fit_groups`).

    The utterances are split by :func:`split_holdout`; the fit uses the training
    ones; the RMSE before and after is computed on both sets.
    """
    from .frames import check_fps
    from .model import load_model

    if fps is not None:
        check_fps(fps, "--fps")
    if max_evals is not None and max_evals < 1:
        raise UsageError(f"--max-evals: the limit on model evaluations must be at least 1, "
                         f"not {max_evals}")
    head = load_model(head_path)
    utts, quantities, notes = load_reference_utterances(
        paths, read_options=read_options, viseme_map=viseme_map, fps=fps, head=head,
        fit_to=fit_to)
    names = [u.name for u in utts]
    train_ix, held_ix = split_holdout(names, holdout, seed=seed)
    train = [utts[i] for i in train_ix]
    held = [utts[i] for i in held_ix]
    problem = TrajectoryProblem(model, train, quantities, head)
    space = ParameterSpace.of_model(model)
    groups = make_groups(space, patterns, tie=tie)
    result = fit_groups(problem.residuals, space, groups, max_nfev=max_evals)
    rmse = {"train": (problem.rmse(result.initial, train), problem.rmse(result.fitted, train))}
    test = held if held else train
    if held:
        rmse["heldout"] = (problem.rmse(result.initial, held), problem.rmse(result.fitted, held))
    before = problem.rmse_per_quantity(result.initial, test)
    after = problem.rmse_per_quantity(result.fitted, test)
    model.set_vector(result.fitted)
    return FitOutcome(str(getattr(model, "name", "?")), model, result, quantities, problem.unit,
                      [u.name for u in train], [u.name for u in held], rmse,
                      {q: (before[q], after[q]) for q in quantities}, notes)


def format_report(o: FitOutcome) -> str:
    """The fit's figures for people: errors before/after and the changed parameters."""
    unit = f" {o.unit}" if o.unit else ""
    lines = [f"fitted {o.model_name} to {len(o.train)} utterances "
             f"({len(o.result.groups)} variables, {o.result.nfev} evaluations, "
             f"{'converged' if o.result.success else 'NOT converged: ' + o.result.message})",
             f"compared: {', '.join(o.quantities)}"]
    for which in ("train", "heldout"):
        if which in o.rmse:
            b, a = o.rmse[which]
            n = len(o.train if which == "train" else o.heldout)
            lines.append(f"RMSE {which:<8} ({n} utt.): before {b:.5g}{unit}, after {a:.5g}{unit}"
                         f" ({(a - b) / b * 100 if b else 0:+.1f} %)")
    if o.heldout:
        lines.append(f"held out: {', '.join(o.heldout)}")
    else:
        lines.append("no utterance held out (--holdout 0): the errors above are training errors")
    lines.append("per quantity (" + ("held out" if o.heldout else "training") + "):")
    for q, (b, a) in o.per_quantity.items():
        lines.append(f"  {q:<18} {b:.5g} -> {a:.5g}{unit}")
    lines.append("fitted:")
    for g, lg, s in zip(o.result.groups, o.result.log_scale, o.result.steps, strict=True):
        how = f"x {s:.5g}" if lg else f"{s:+.5g}"
        if len(g.indices) == 1:
            i = g.indices[0]
            lines.append(f"  {g.name}: {o.result.initial[i]:.5g} -> {o.result.fitted[i]:.5g} "
                         f"({how})")
        else:
            lines.append(f"  {g.name} ({len(g.indices)} entries): {how}")
    lines += [f"note: {n}" for n in o.notes]
    return "\n".join(lines) + "\n"
