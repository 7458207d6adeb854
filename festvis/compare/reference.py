"""Reference trajectories (measured or from another system) and agreement with them.

A reference is a CSV file of articulatory parameters and/or geometric measures
over time, the format that ``festvis curves --format csv`` writes, so one
model's curves can serve as another's reference:

- a header line naming the columns; lines starting with ``#`` are comments;
- a time column: ``time`` or ``time_s`` or ``t`` (seconds), or ``time_ms`` (ms);
- any of the parameter columns ``jaw1 lips1 lips2 lips3 jaw2 lar1`` and of the
  measure columns ``lip_aperture_mm lip_width_mm lip_protrusion_mm jaw_opening_mm
  lowerlip_teeth_mm`` (the ``_mm`` may be left off); other columns (``frame``,
  ``viseme``...) are ignored;
- times strictly increasing; values finite numbers.

Agreement is the RMSE and Pearson correlation, per column, between a model's
trajectory evaluated at the reference's times and the reference.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..fields import parse_number
from ..fileio import read_input_bytes
from ..parameters import PARAMS

#: The geometric measures (mm) a reference may hold.
MEASURES = ("lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm", "jaw_opening_mm",
            "lowerlip_teeth_mm")

_TIME_S = ("time", "time_s", "t", "seconds")
_TIME_MS = ("time_ms",)


@dataclass(frozen=True)
class Reference:
    """Reference trajectories over time.

    Attributes
    ----------
    times
        (T,) strictly increasing times in seconds.
    columns
        Canonical column name (a parameter or a measure) -> (T,) values.
    source
        The file it was read from.
    """

    times: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""

    @property
    def params(self) -> list[str]:
        """The parameter columns present, in model order."""
        return [p for p in PARAMS if p in self.columns]

    @property
    def measures(self) -> list[str]:
        """The measure columns present, in the order of :data:`MEASURES`."""
        return [m for m in MEASURES if m in self.columns]

    @property
    def has_all_params(self) -> bool:
        """True when every articulatory parameter is given (a full alpha trajectory)."""
        return len(self.params) == len(PARAMS)

    def alpha(self) -> np.ndarray:
        """The (T, 6) parameter trajectory; only valid when :attr:`has_all_params`."""
        return np.stack([self.columns[p] for p in PARAMS], axis=1)


def _canonical(name: str) -> str | None:
    n = name.strip().lower()
    if n in PARAMS or n in MEASURES:
        return n
    if n + "_mm" in MEASURES:
        return n + "_mm"
    return None


def _time_column(names: list[str], source: str, head_no: int) -> tuple[int, float]:
    """The time column's index and its unit in seconds (1 for s, 0.001 for ms)."""
    for k, h in enumerate(h.lower() for h in names):
        if h in _TIME_S:
            return k, 1.0
        if h in _TIME_MS:
            return k, 0.001
    raise InputError("no time column in the header (expected 'time', 'time_s' or "
                     "'time_ms')", file=source, line=head_no)


def _value_columns(names: list[str], time_col: int, source: str, head_no: int
                   ) -> dict[int, str]:
    """The parameter and measure columns: index -> canonical name (each at most once)."""
    cols: dict[int, str] = {}
    for k, h in enumerate(names):
        c = _canonical(h)
        if c is not None and k != time_col:
            if c in cols.values():
                raise InputError(f"column {h!r} appears twice", file=source, line=head_no)
            cols[k] = c
    if not cols:
        raise InputError("no parameter or measure column in the header (expected some of "
                         + " ".join(PARAMS + MEASURES) + ")", file=source, line=head_no)
    return cols


def parse_reference(text: str, source: str = "<reference>") -> Reference:
    """Parse the text of a reference CSV (see the module docstring).

    Raises
    ------
    InputError
        Naming the file and line: no header, no time column, no usable column,
        a non-numeric or missing value, times not increasing, fewer than two rows.
    """
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("empty reference file: expected a CSV header and rows", file=source)
    dialect = csv.excel_tab if "\t" in lines[0][1] and "," not in lines[0][1] else csv.excel
    head_no, head = lines[0]
    header = next(csv.reader(io.StringIO(head), dialect))
    names = [h.strip() for h in header]
    time_col, time_scale = _time_column(names, source, head_no)
    cols = _value_columns(names, time_col, source, head_no)
    times: list[float] = []
    values: dict[str, list[float]] = {c: [] for c in cols.values()}
    for line_no, ln in lines[1:]:
        row = next(csv.reader(io.StringIO(ln), dialect))
        if len(row) < len(names):
            raise InputError(f"expected {len(names)} columns, found {len(row)}", file=source,
                             line=line_no)
        for k in [time_col, *cols]:
            v = parse_number(row[k], f"column {names[k]!r}:", file=source, line=line_no)
            if k == time_col:
                t = v * time_scale
                if times and t <= times[-1]:
                    raise InputError(f"time {row[k].strip()} does not increase", file=source,
                                     line=line_no)
                times.append(t)
            else:
                values[cols[k]].append(v)
    if len(times) < 2:
        raise InputError("a reference needs at least two rows", file=source)
    return Reference(np.asarray(times), {c: np.asarray(v) for c, v in values.items()},
                     source=source)


def read_reference(path: str | os.PathLike[str]) -> Reference:
    """Read a reference CSV file (``"-"`` for standard input)."""
    data = read_input_bytes(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError("not UTF-8 text; expected a CSV file", file=path) from None
    return parse_reference(text, source=str(path))


@dataclass(frozen=True)
class Agreement:
    """Agreement of one model's trajectory with the reference for one column.

    Attributes
    ----------
    model
        The coarticulation model.
    quantity
        The parameter or measure.
    kind
        ``"parameter"`` or ``"measure"``.
    unit
        ``"mm"`` for measures, ``""`` for (dimensionless) parameters.
    rmse
        Root mean square error over the compared frames, in ``unit``.
    r
        Pearson correlation; NaN when either side is constant.
    n
        Number of compared frames.
    """

    model: str
    quantity: str
    kind: str
    unit: str
    rmse: float
    r: float
    n: int


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two equal-length arrays; NaN if either is constant."""
    a = np.asarray(a, dtype=float) - np.mean(a)
    b = np.asarray(b, dtype=float) - np.mean(b)
    den = math.sqrt(float(a @ a) * float(b @ b))
    if den <= 1e-12 * max(1.0, len(a)):
        return float("nan")
    return float(a @ b) / den


def agreement(model: str, predicted: Mapping[str, np.ndarray], reference: Reference,
              mask: np.ndarray | None = None) -> list[Agreement]:
    """RMSE and correlation per column the reference and ``predicted`` share.

    Parameters
    ----------
    predicted
        Column name -> (T,) values at ``reference.times``.
    mask
        (T,) booleans: the reference frames to compare (e.g. those within the
        utterance); all when None.
    """
    out = []
    sel = np.ones(len(reference.times), bool) if mask is None else np.asarray(mask, bool)
    for name in reference.params + reference.measures:
        if name not in predicted:
            continue
        p = np.asarray(predicted[name], dtype=float)[sel]
        r = reference.columns[name][sel]
        if len(r) == 0:
            continue
        kind = "parameter" if name in PARAMS else "measure"
        out.append(Agreement(model, name, kind, "" if kind == "parameter" else "mm",
                             float(np.sqrt(np.mean((p - r) ** 2))), pearson(p, r), len(r)))
    return out
