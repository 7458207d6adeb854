"""The interface every coarticulation model implements, and helpers they share.

A coarticulation model turns the timed targets of an utterance (key frames with
their six articulatory parameters, see :mod:`festvis.visemes`) into the parameters
at any requested times::

    alpha = model.trajectory(segments, targets, times)   # (T, 6)

Models follow scikit-learn's estimator conventions: every setting is a
constructor argument stored under the same name, :meth:`~CoarticulationModel.get_params`
returns them, :meth:`~CoarticulationModel.set_params` changes them, and a model
never keeps state from one utterance to the next. Models with numeric
parameters worth fitting also expose them as a flat vector
(:meth:`~CoarticulationModel.get_vector`, :meth:`~CoarticulationModel.set_vector`,
:meth:`~CoarticulationModel.vector_names`, :meth:`~CoarticulationModel.vector_bounds`).
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from ..errors import UsageError
from ..segments import Segment
from ..visemes import Target, target_matrix


class CoarticulationModel:
    """Base class (and protocol) of coarticulation models.

    Subclasses set :attr:`name`, take their settings as keyword arguments of
    ``__init__`` (stored as attributes of the same name) and implement
    :meth:`_trajectory`. Third-party models may also just provide a
    ``trajectory(segments, targets, times)`` method and ``get_params()``.
    """

    #: Registry name of the model (``"spline"``, ``"cohen-massaro"`` ...).
    name: ClassVar[str] = "?"

    # -- scikit-learn style parameters ------------------------------------
    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values()
                if p.name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The model's settings, as given to the constructor."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params: Any) -> CoarticulationModel:
        """Change settings (as the constructor would take them); returns ``self``."""
        valid = self._param_names()
        for key, value in params.items():
            if key not in valid:
                raise UsageError(f"coarticulation model {self.name!r} has no parameter "
                                 f"{key!r}; its parameters: {', '.join(valid) or 'none'}")
            setattr(self, key, value)
        self._validate()
        return self

    def _validate(self) -> None:
        """Check the settings (raise :class:`UsageError`); called after set_params."""

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items()
                         if not isinstance(v, dict))
        return f"{type(self).__name__}({args})"

    # -- flat parameter vector (for fitting) -------------------------------
    def vector_names(self) -> list[str]:
        """Names of the entries of :meth:`get_vector` (empty: nothing to fit)."""
        return []

    def get_vector(self) -> np.ndarray:
        """The model's numeric parameters as a flat float vector."""
        return np.zeros(0)

    def set_vector(self, vector: Sequence[float] | np.ndarray) -> CoarticulationModel:
        """Set the parameters from a flat vector (as :meth:`get_vector` returns); ``self``."""
        if len(vector):
            raise UsageError(f"coarticulation model {self.name!r} has no numeric parameters")
        return self

    def vector_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of every vector entry (for bounded least squares)."""
        return np.zeros(0), np.zeros(0)

    # -- the work -------------------------------------------------------------
    def trajectory(self, segments: Sequence[Segment], targets: Sequence[Target],
                   times: Sequence[float] | np.ndarray) -> np.ndarray:
        """Articulatory parameters at ``times``.

        Parameters
        ----------
        segments
            The utterance's segments (times in seconds).
        targets
            Key frames in time order, each with ``alpha`` set (at least one).
        times
            Times in seconds at which to evaluate, shape ``(T,)``, any order.

        Returns
        -------
        ndarray, shape (T, 6)
            alpha at each time; finite, continuous in time.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        if not len(targets):
            raise ValueError("a trajectory needs at least one target")
        if not np.all(np.isfinite(times)):
            raise ValueError("times must be finite")
        order = None
        if times.size > 1 and np.any(np.diff(times) < 0):
            order = np.argsort(times, kind="stable")
            times = times[order]
        out = np.asarray(self._trajectory(list(segments), list(targets), times), dtype=float)
        if order is not None:
            unsorted = np.empty_like(out)
            unsorted[order] = out
            out = unsorted
        return out

    def _trajectory(self, segments: list[Segment], targets: list[Target],
                    times: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


def keyframe_knots(targets: Sequence[Target]) -> tuple[np.ndarray, np.ndarray]:
    """The key frames of ``targets`` as interpolation knots.

    Every target contributes its :attr:`~festvis.visemes.Target.knots` (one time, or
    each frame of a hold) with its alpha. Knots at the same time (two targets
    snapped onto one frame, zero-length phones) are merged into one whose value
    is their mean, so the knot times are strictly increasing.

    Returns
    -------
    x : ndarray, shape (N,)
        Knot times in seconds, strictly increasing.
    y : ndarray, shape (N, 6)
        alpha at each knot.
    """
    alpha = target_matrix(targets)
    counts = np.array([len(t.knots) for t in targets])
    x = np.concatenate([np.asarray(t.knots, dtype=float) for t in targets])
    y = np.repeat(alpha, counts, axis=0)
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    # merge knots closer than a microsecond
    new = np.concatenate(([True], np.diff(x) > 1e-6))
    if new.all():
        return x, y
    group = np.cumsum(new) - 1
    n = group[-1] + 1
    sums = np.zeros((n, y.shape[1]))
    np.add.at(sums, group, y)
    cnt = np.bincount(group, minlength=n)[:, None]
    xs = x[new]
    return xs, sums / cnt


def target_spans(targets: Sequence[Target]) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (s) of each target's key span (equal for a point target)."""
    t0 = np.array([t.time for t in targets], dtype=float)
    t1 = np.array([t.end for t in targets], dtype=float)
    return t0, t1
