"""Per-phone-class, per-parameter coefficient tables (TOML data) for coarticulation models.

A table file (``viseme_maps/coarticulation/<name>.toml``) has

``[classes]``
    class name -> list of corpus phones / viseme labels in that class;
``[<section>.<class>]``
    for each class, each coefficient as one number (all six articulatory
    parameters) or a list of six (jaw1, lips1, lips2, lips3, jaw2, lar1).

:class:`ClassTable` holds the parsed coefficients as ``(6,)`` arrays and maps a
target to its class.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, UsageError
from ..fileio import read_toml
from ..parameters import PARAMS
from ..resources import data_dir
from ..visemes import Target

SUBDIR = "coarticulation"


def table_path(name: str | Path) -> Path:
    """Resolve a shipped table name (``"cohen-massaro"``) or a path to a TOML file."""
    text = str(name)
    p = Path(text)
    if text.endswith(".toml") or "/" in text:
        if not p.is_file():
            raise InputError("no such coarticulation parameter file", file=p)
        return p
    path = data_dir("viseme_maps") / SUBDIR / f"{text}.toml"
    if not path.is_file():
        names = sorted(q.stem for q in (data_dir("viseme_maps") / SUBDIR).glob("*.toml"))
        raise UsageError(f"no coarticulation parameter table named {text!r}; available: "
                         + ", ".join(names))
    return path


def read_table(spec: str | Path | dict[str, Any]) -> tuple[dict[str, Any], str]:
    """Return the raw table (a deep copy when given a dict) and where it came from."""
    if isinstance(spec, dict):
        return copy.deepcopy(spec), "<parameters>"
    path = table_path(spec)
    return read_toml(path, "a TOML coarticulation parameter table"), str(path)


@dataclass
class ClassTable:
    """Coefficients per phone class and articulatory parameter.

    Attributes
    ----------
    classes
        Phone / viseme label -> class name.
    order
        Class names in the order of the file.
    coef
        ``coef[class][key]`` is a ``(6,)`` float array.
    keys
        The coefficient names every class has.
    source
        Where the table came from (for error messages).
    """

    classes: dict[str, str]
    order: list[str]
    coef: dict[str, dict[str, np.ndarray]]
    keys: tuple[str, ...]
    source: str

    @classmethod
    def parse(cls, raw: dict[str, Any], section: str, keys: tuple[str, ...],
              source: str, defaults: dict[str, float] | None = None) -> ClassTable:
        """Parse ``raw[section]`` with coefficients ``keys`` (missing ones from ``defaults``)."""
        members = raw.get("classes")
        if not isinstance(members, dict) or not members:
            raise InputError("a coarticulation table needs a [classes] table", file=source)
        classes: dict[str, str] = {}
        for name, phones in members.items():
            if not isinstance(phones, list) or not all(isinstance(p, str) for p in phones):
                raise InputError(f"classes.{name} must be a list of phones", file=source)
            for p in phones:
                if p in classes:
                    raise InputError(f"phone {p!r} is in classes {classes[p]!r} and {name!r}",
                                     file=source)
                classes[p] = name
        body = raw.get(section, {})
        coef: dict[str, dict[str, np.ndarray]] = {}
        for name in members:
            entry = body.get(name)
            if not isinstance(entry, dict):
                raise InputError(f"class {name!r} has no [{section}.{name}] table", file=source)
            unknown = set(entry) - set(keys)
            if unknown:
                raise InputError(f"[{section}.{name}]: unknown key(s) {sorted(unknown)}; "
                                 f"expected {list(keys)}", file=source)
            coef[name] = {}
            for key in keys:
                value = entry.get(key, (defaults or {}).get(key))
                if value is None:
                    raise InputError(f"[{section}.{name}] needs {key!r}", file=source)
                arr = np.broadcast_to(np.asarray(value, dtype=float), (len(PARAMS),)).copy() \
                    if np.ndim(value) == 0 else np.asarray(value, dtype=float)
                if arr.shape != (len(PARAMS),) or not np.all(np.isfinite(arr)):
                    raise InputError(f"[{section}.{name}] {key} must be one number or "
                                     f"{len(PARAMS)} ({', '.join(PARAMS)})", file=source)
                coef[name][key] = arr
        extra = set(body) - set(members)
        if extra:
            raise InputError(f"[{section}] has classes not in [classes]: {sorted(extra)}",
                             file=source)
        return cls(classes, list(members), coef, keys, source)

    def to_dict(self, section: str) -> dict[str, Any]:
        """The table in the TOML layout (lists of six floats)."""
        members: dict[str, list[str]] = {name: [] for name in self.order}
        for phone, name in self.classes.items():
            members[name].append(phone)
        return {"classes": members,
                section: {name: {k: [float(x) for x in self.coef[name][k]] for k in self.keys}
                          for name in self.order}}

    def class_of(self, target: Target) -> str:
        """The class of a target: by its corpus phone (consonants) or viseme label."""
        key = target.part if target.role == "consonant" else target.viseme
        try:
            return self.classes[key]
        except KeyError:
            raise UsageError(f"coarticulation table {self.source} has no class for "
                             f"{key!r} (phone {target.phone!r})") from None

    def per_target(self, targets: list[Target]) -> dict[str, np.ndarray]:
        """Each coefficient for every target: ``key -> (K, 6)`` array."""
        names = [self.class_of(t) for t in targets]
        return {k: np.array([self.coef[n][k] for n in names]).reshape(len(targets), -1)
                for k in self.keys}

    # flat vector --------------------------------------------------------
    def vector_names(self) -> list[str]:
        return [f"{c}.{k}.{p}" for c in self.order for k in self.keys for p in PARAMS]

    def get_vector(self) -> np.ndarray:
        return np.concatenate([self.coef[c][k] for c in self.order for k in self.keys])

    def set_vector(self, vector: np.ndarray) -> None:
        v = np.asarray(vector, dtype=float).reshape(-1)
        n = len(PARAMS)
        expected = len(self.order) * len(self.keys) * n
        if v.size != expected:
            raise UsageError(f"parameter vector has {v.size} entries, expected {expected}")
        i = 0
        for c in self.order:
            for k in self.keys:
                self.coef[c][k] = v[i:i + n].copy()
                i += n
