"""Coarticulation models: from timed targets to articulatory parameters over time.

Every model implements :class:`CoarticulationModel` (``trajectory(segments,
targets, times) -> (T, 6)``, scikit-learn style settings). Models are found by
name in a registry::

    from festvis.coarticulation import get_model, available_models
    model = get_model("cohen-massaro", cutoff=9.0)
    alpha = model.trajectory(utt.segments, targets, times)

Built in: ``spline`` (the paper's), ``linear``, ``pchip``, ``cohen-massaro``, ``cosi`` and
``ohman``. Another package adds a model without touching festvis by declaring an
entry point in the group ``festvis.coarticulation``::

    [project.entry-points."festvis.coarticulation"]
    my-model = "mypackage.module:MyModel"

The entry point names a class (or factory) called with the model's settings as
keyword arguments; the object it returns needs a ``trajectory`` method.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

from ..errors import UsageError
from ..parameters import PARAMS
from .base import CoarticulationModel, keyframe_knots

ENTRY_POINT_GROUP = "festvis.coarticulation"

#: Built-in models: name -> "module:Class" (imported on first use).
BUILTIN: dict[str, str] = {
    "spline": "festvis.coarticulation.spline:SplineModel",
    "linear": "festvis.coarticulation.linear:LinearModel",
    "pchip": "festvis.coarticulation.pchip:PchipModel",
    "cohen-massaro": "festvis.coarticulation.cohen_massaro:CohenMassaroModel",
    "ohman": "festvis.coarticulation.ohman:OhmanModel",
    "cosi": "festvis.coarticulation.cosi:CosiModel",
}

_registered: dict[str, Callable[..., Any]] = {}

__all__ = [
    "BUILTIN", "ENTRY_POINT_GROUP", "PARAMS", "CoarticulationModel", "available_models",
    "get_model", "keyframe_knots", "register_model",
]


def register_model(name: str, factory: Callable[..., Any]) -> None:
    """Register a model class (or factory) under ``name`` for this process."""
    _registered[name] = factory


def _plugins() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def available_models() -> list[str]:
    """Names of every model: built in, registered, and from installed entry points."""
    return sorted({*BUILTIN, *_registered, *_plugins()})


def _resolve(name: str) -> Callable[..., Any]:
    if name in _registered:
        return _registered[name]
    if name in BUILTIN:
        module, _, attr = BUILTIN[name].partition(":")
        return getattr(importlib.import_module(module), attr)
    plugins = _plugins()
    if name in plugins:
        try:
            return plugins[name].load()
        except Exception as exc:  # a broken plugin is the environment's fault, not a bug here
            raise UsageError(f"coarticulation model {name!r} (entry point "
                             f"{plugins[name].value}) cannot be loaded: {exc}") from None
    raise UsageError(f"no coarticulation model named {name!r}; available: "
                     + ", ".join(available_models()))


def get_model(name: str | CoarticulationModel, **params: Any) -> CoarticulationModel:
    """Return a new model ``name`` with the given settings.

    Parameters
    ----------
    name
        A registry name (see :func:`available_models`), or a model object (returned
        as is, with ``params`` applied through ``set_params``).
    **params
        Settings of the model (its constructor's keyword arguments).

    Raises
    ------
    UsageError
        Unknown model or setting.
    """
    if not isinstance(name, str):
        if not params:
            return name
        if not callable(getattr(name, "set_params", None)):
            raise UsageError(f"coarticulation model {name!r} takes no settings")
        return name.set_params(**params)
    factory = _resolve(name)
    try:
        model = factory(**params)
    except TypeError as exc:
        raise UsageError(f"coarticulation model {name!r}: {exc}") from None
    if not callable(getattr(model, "trajectory", None)):
        raise UsageError(f"coarticulation model {name!r} has no trajectory() method")
    return model


def parse_params(items: list[str]) -> dict[str, Any]:
    """Model settings from ``--param KEY=VALUE`` items, each VALUE as JSON or else as text.

    ``["cutoff=9", "bc_type=natural"]`` -> ``{"cutoff": 9, "bc_type": "natural"}``.

    Raises
    ------
    UsageError
        For an item without ``=`` or with an empty key.
    """
    import json

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--param {item!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out
