"""The reference points: which model points are marked in the photos (paper section 3.1).

They are data, in ``reference_points.toml`` beside this module: the features the paper's
figure 4 shows (eye corners, nose root and tip, lip corners and midpoints, chin) and
points on the outline of each projection (top of the head, the sides of the head, the
back of the head and neck), the paper's "points on the edge of the 2D-projections ...
so that DFFD can work correctly". ``docs/individualize_reference_points.png`` shows
them on the generic head (``scripts/individualize_diagram.py`` draws it).

Each entry names the views it is marked in (``front``, ``profile``), optionally the
profile ``side`` it belongs to (a left lip corner is marked in a left profile photo
only), and how to find it on a model: a model ``landmark`` or point name, or a
geometric ``rule`` (the extreme point along an axis among the points that pass some
filters) over the neutral model points or, for the outline of the whole head, over
the render mesh's vertices (``on = "mesh"``), so that any model with the measures'
landmarks can be individualized.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError

DATA_FILE = Path(__file__).with_name("reference_points.toml")
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class ReferencePoint:
    """One reference point.

    Attributes
    ----------
    name
        Identifier used in landmark files (``"eye_outer_left"``).
    label
        Short human name (``"Left eye, outer corner"``).
    help
        Where it lies, for the person marking it.
    views
        The views it is marked in: a subset of ``("front", "profile")``.
    side
        ``"left"``/``"right"``: only marked in a profile photo of that side; ``None``: any.
    landmark
        Model landmark names to try, in order.
    rule
        Geometric rule used when the model has none of those landmarks (see
        :func:`apply_rule`).
    edge
        True for outline ("edge") points.
    """

    name: str
    label: str
    help: str
    views: tuple[str, ...]
    side: str | None = None
    landmark: tuple[str, ...] = ()
    rule: dict[str, Any] = field(default_factory=dict)
    edge: bool = False

    def in_view(self, view: str, side: str) -> bool:
        """Whether this point is marked in ``view`` (a profile photo of ``side``)."""
        if view not in self.views:
            return False
        return view == "front" or self.side is None or self.side == side


@cache
def load_reference_points(path: Path = DATA_FILE) -> tuple[ReferencePoint, ...]:
    """The reference points defined in ``path`` (the shipped file by default)."""
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    out = []
    for entry in data.get("point", []):
        landmark = entry.get("landmark", ())
        out.append(ReferencePoint(
            name=entry["name"], label=entry["label"], help=entry.get("help", ""),
            views=tuple(entry["views"]), side=entry.get("side"),
            landmark=(landmark,) if isinstance(landmark, str) else tuple(landmark),
            rule=dict(entry.get("rule", {})), edge=bool(entry.get("edge", False))))
    names = [p.name for p in out]
    if len(set(names)) != len(names):
        raise ModelError("duplicate reference point names", file=path)
    return tuple(out)


def points_for(view: str, side: str, refs: tuple[ReferencePoint, ...] | None = None,
               ) -> list[ReferencePoint]:
    """The reference points marked in ``view`` (with a profile photo of ``side``), in order."""
    refs = load_reference_points() if refs is None else refs
    return [p for p in refs if p.in_view(view, side)]


def apply_rule(rule: dict[str, Any], points: np.ndarray, found: dict[str, np.ndarray],
               ) -> int | None:
    """The index of the point of ``points`` (M, 3) that ``rule`` selects, or None.

    ``found`` maps the reference points found so far to their positions (3,).

    Rule keys (all optional except ``extreme``):

    ``extreme``
        ``"+x"``, ``"-y"``...: the point with the largest (``+``) or smallest (``-``)
        coordinate among the candidates.
    ``midline``
        true: only points with ``|x| <= 0.25`` cm.
    ``side``
        ``"left"`` (x > 0.25 cm) or ``"right"`` (x < -0.25 cm).
    ``front``
        true: only the front half (z above the mean z of all the points).
    ``on``
        ``"points"`` (default: the model points) or ``"mesh"`` (the render vertices).
    ``near_y`` / ``near_z`` / ``near_x``
        ``[name, band_cm]``: within ``band_cm`` of that coordinate of an already
        found reference point (plus ``offset_y`` / ``offset_z`` / ``offset_x`` cm).
    ``below`` / ``above``
        a name: strictly lower / higher (y) than that reference point.
    """
    p = np.asarray(points, dtype=float)
    ok = np.ones(len(p), dtype=bool)
    if rule.get("midline"):
        ok &= np.abs(p[:, 0]) <= 0.25
    side = rule.get("side")
    if side == "left":
        ok &= p[:, 0] > 0.25
    elif side == "right":
        ok &= p[:, 0] < -0.25
    if rule.get("front"):
        ok &= p[:, 2] > p[:, 2].mean()
    for key, axis in (("near_x", 0), ("near_y", 1), ("near_z", 2)):
        if key in rule:
            name, band = rule[key]
            centre = found[name][axis] + float(rule.get("offset_" + key[-1], 0.0))
            ok &= np.abs(p[:, axis] - centre) <= float(band)
    if "below" in rule:
        ok &= p[:, 1] < found[rule["below"]][1]
    if "above" in rule:
        ok &= p[:, 1] > found[rule["above"]][1]
    if not ok.any():
        return None
    ext = rule["extreme"]
    sign = 1.0 if ext[0] == "+" else -1.0
    values = sign * p[:, _AXES[ext[1]]]
    values[~ok] = -np.inf
    # ties (within 0.1 mm: a mesh's rings) go to the point nearest the band's centre
    tied = np.flatnonzero(values >= values.max() - 0.01)
    if len(tied) > 1 and "near_y" in rule:
        centre = found[rule["near_y"][0]][1] + float(rule.get("offset_y", 0.0))
        return int(tied[np.argmin(np.abs(p[tied, 1] - centre))])
    return int(tied[0])


@dataclass(frozen=True)
class Anchor:
    """Where a reference point lies on the base head.

    Attributes
    ----------
    kind
        ``"point"`` (a model point) or ``"vertex"`` (a render-mesh vertex, for outline
        points beyond the model points, such as the top and the back of the head).
    index
        Its index among the model points or the render vertices.
    position
        (3,) its position on the neutral head, cm.
    """

    kind: str
    index: int
    position: np.ndarray


def _by_name(model, names: tuple[str, ...]) -> int | None:
    for n in names:
        if n in model.landmarks:
            return int(model.landmarks[n])
    for n in names:
        if n in model.point_names:
            return int(model.point_names.index(n))
    return None


def resolve(model, neutral: np.ndarray, refs: tuple[ReferencePoint, ...] | None = None,
            ) -> dict[str, Anchor]:
    """Find each reference point on the neutral base head ``neutral`` (P, 3).

    A point's ``landmark`` names are looked up among the model's landmarks, then among
    its point names; failing that its ``rule`` is applied to the model points, or with
    ``on = "mesh"`` to the render vertices of the neutral head.

    Raises
    ------
    ModelError
        If a reference point is neither found by name nor by its rule.
    """
    refs = load_reference_points() if refs is None else refs
    mesh = None
    found: dict[str, Anchor] = {}
    for ref in refs:
        idx = _by_name(model, ref.landmark)
        anchor = None
        if idx is not None:
            anchor = Anchor("point", idx, neutral[idx].copy())
        elif ref.rule:
            on_mesh = ref.rule.get("on", "points") == "mesh"
            if on_mesh and mesh is None:
                mesh = model.render_from_points(neutral)
            cloud = mesh if on_mesh else neutral
            try:
                k = apply_rule(ref.rule, cloud, {n: a.position for n, a in found.items()})
            except KeyError as exc:
                raise ModelError(f"reference point {ref.name}: its rule refers to {exc}, which "
                                 "is defined later or missing", file=DATA_FILE) from None
            if k is not None:
                anchor = Anchor("vertex" if on_mesh else "point", k, cloud[k].copy())
        if anchor is None:
            raise ModelError(f"the model has no point for reference point {ref.name!r} "
                             f"(landmark {' or '.join(ref.landmark) or '-'}; no rule matched)",
                             file=model.metadata.get("path"))
        found[ref.name] = anchor
    return found
