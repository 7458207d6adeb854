"""Which coarticulation models a comparison runs: parsing ``--models``.

``--models`` is a comma-separated list; each entry is

- a registry name (``spline``, ``cohen-massaro``) with the model's defaults,
- ``NAME@PARAMS.toml``: that model with the parameters of a file written by
  ``festvis fit`` (see :mod:`festvis.compare.paramsfile`), or
- ``PARAMS.toml`` alone: the model the file names, with its parameters.

Each gets a label for plots, tables and the video: the name, or
``NAME@STEM`` for parameters from a file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import UsageError
from .paramsfile import load_params_file


@dataclass(frozen=True)
class ModelSpec:
    """One model of a comparison.

    Attributes
    ----------
    label
        How reports name it.
    name
        Registry name of the coarticulation model.
    params
        Constructor parameters (empty: the defaults).
    params_file
        Where the parameters came from, if from a file.
    """

    label: str
    name: str
    params: dict[str, Any] = field(default_factory=dict)
    params_file: Path | None = None


def parse_models(text: str) -> list[ModelSpec]:
    """Parse a ``--models`` value into model specs (see the module docstring).

    Raises
    ------
    UsageError
        For an empty list, an empty entry, a parameter file for another model, or
        two entries with the same label.
    InputError
        For an unreadable or malformed parameter file.
    """
    entries = [e.strip() for e in text.split(",")]
    if not text.strip() or any(not e for e in entries):
        raise UsageError(f"--models: expected a comma-separated list of model names, got "
                         f"{text!r}")
    specs: list[ModelSpec] = []
    for e in entries:
        name, _, path = e.partition("@")
        if not path and name.lower().endswith(".toml"):
            name, path = "", name
        if path:
            file_model, params = load_params_file(path)
            if name and file_model != name:
                raise UsageError(f"--models {e}: the parameter file is for model "
                                 f"{file_model!r}, not {name!r}")
            label = f"{file_model}@{Path(path).stem}"
            specs.append(ModelSpec(label, file_model, params, Path(path)))
        else:
            specs.append(ModelSpec(name, name))
    labels = [s.label for s in specs]
    dupes = sorted({x for x in labels if labels.count(x) > 1})
    if dupes:
        raise UsageError(f"--models names {', '.join(dupes)} more than once")
    return specs
