"""Coarticulation parameter files: what ``festvis fit`` writes and curves/compare read back.

A parameter file is TOML::

    # festvis coarticulation parameters
    model = "cohen-massaro"       # registry name of the coarticulation model
    table = "params"              # optional: the setting that takes this very file

    [params]                      # other settings: keyword arguments of the model
    cutoff = 7.0

    [fit]                         # optional, informational (ignored when loading)
    rmse_heldout_before = 0.21

    [classes]                     # with `table`: the model's coefficient table, in
    vowel = ["a", "a:", ...]      # the layout of viseme_maps/coarticulation/*.toml
    [dominance.vowel]
    a = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

Models whose coefficients live in such a table (``cohen-massaro``, ``ohman``)
get the table at the top level of the file, so the same file also works where a
coefficient table is expected: ``festvis curves --coarticulation cohen-massaro
--param params=fitted.toml``. :func:`load_params_file` returns the model name
and the settings that rebuild the model, ``get_model(model, **params)``, with
the ``table`` setting pointing at the file itself.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_toml, write_text_atomic

HEADER = "# festvis coarticulation parameters"
#: Top-level keys of the file itself (everything else belongs to the coefficient table).
OWN_KEYS = ("model", "table", "params", "fit")


def load_params_file(path: str | os.PathLike[str]) -> tuple[str, dict[str, Any]]:
    """Read a parameter file; return ``(model name, settings)``.

    Raises
    ------
    InputError
        Naming the file (and the line for TOML syntax errors): not TOML, no
        ``model`` string, ``params`` not a table, ``table`` without a ``[classes]``
        table.
    """
    doc = read_toml(path, "a TOML parameter file")
    model = doc.get("model")
    if not isinstance(model, str) or not model:
        raise InputError("no 'model = \"NAME\"' line (the coarticulation model the "
                         "parameters belong to)", file=path)
    params = doc.get("params", {})
    if not isinstance(params, dict):
        raise InputError("'params' must be a table of the model's settings", file=path)
    params = dict(params)
    table = doc.get("table")
    if table is not None:
        if not isinstance(table, str) or not table:
            raise InputError("'table' must name the setting that takes the coefficient table",
                             file=path)
        if not isinstance(doc.get("classes"), dict):
            raise InputError(f"'table = \"{table}\"' but the file has no [classes] table",
                             file=path)
        params[table] = str(path)
    return model, params


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _string(k)


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(float(v))
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, Path):
        return _string(str(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if hasattr(v, "tolist"):  # numpy scalars and arrays
        return _value(v.tolist())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _table(name: str, table: Mapping[str, Any], lines: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, Mapping) and v is not None}
    tables = {k: v for k, v in table.items() if isinstance(v, Mapping)}
    if name and (scalars or not tables):
        lines.append(f"\n[{name}]")
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables.items():
        _table(f"{name}.{_key(k)}" if name else _key(k), v, lines)


def is_coefficient_table(value: Any) -> bool:
    """True for a coefficient table in the viseme_maps/coarticulation layout (has classes)."""
    return isinstance(value, Mapping) and isinstance(value.get("classes"), Mapping)


def dumps_params(model: str, params: Mapping[str, Any], fit: Mapping[str, Any] | None = None,
                 comments: tuple[str, ...] = ()) -> str:
    """Serialize a parameter file (see the module docstring).

    A setting whose value is a coefficient table (:func:`is_coefficient_table`)
    is written at the top level with ``table = "<setting>"``; ``None`` values
    are left out.
    """
    table_keys = [k for k, v in params.items() if is_coefficient_table(v)]
    if len(table_keys) > 1:
        raise ValueError("a parameter file holds at most one coefficient table")
    lines = [HEADER, *(f"# {c}" for c in comments), f"model = {_string(model)}"]
    table: Mapping[str, Any] = params[table_keys[0]] if table_keys else {}
    clash = [k for k in table if k in OWN_KEYS]
    if clash:
        raise ValueError(f"coefficient table has reserved keys {clash}")
    if table_keys:
        lines.append(f"table = {_string(table_keys[0])}")
        for k, v in table.items():  # the table's own top-level values come before any [header]
            if not isinstance(v, Mapping) and v is not None:
                lines.append(f"{_key(k)} = {_value(v)}")
    rest = {k: v for k, v in params.items() if k not in table_keys}
    lines.append("\n[params]")
    _table("", {k: v for k, v in rest.items() if not isinstance(v, Mapping)}, lines)
    for k, v in rest.items():
        if isinstance(v, Mapping):
            _table(f"params.{_key(k)}", v, lines)
    if fit:
        _table("fit", dict(fit), lines)
    for k, v in table.items():
        if isinstance(v, Mapping):
            _table(_key(k), v, lines)
    return "\n".join(lines) + "\n"


def write_params_file(path: str | os.PathLike[str], model: str, params: Mapping[str, Any],
                      fit: Mapping[str, Any] | None = None, comments: tuple[str, ...] = ()
                      ) -> Path:
    """Write a parameter file atomically; return its path."""
    write_text_atomic(path, dumps_params(model, params, fit, comments))
    return Path(path)
