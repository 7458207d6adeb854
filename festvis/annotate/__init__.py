"""``festvis annotate``: a local web page to mark the reference points on two photos.

The page asks for each reference point in turn (all of the frontal photo's, then the
profile's), shows where it lies on the base model, lets the user click it, drag points
to correct them, zoom and pan, and saves a landmark file (see
:mod:`festvis.individualize.landmarks`) that ``festvis individualize`` reads.

:func:`page_config` builds what the page is told; :func:`make_saver` checks and writes
what it sends back; :class:`~festvis.annotate.server.AnnotationServer` serves both.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..individualize.landmarks import (
    FORMAT,
    VERSION,
    Landmarks,
    landmarks_from_json,
    landmarks_to_json,
    write_landmarks,
)
from .server import LOOPBACK, AnnotationServer, check_bind_address, image_size

__all__ = ["LOOPBACK", "AnnotationServer", "check_bind_address", "make_saver", "page_config"]


def _steps(refs, side: str) -> list[dict[str, str]]:
    from ..individualize.reference import points_for

    return [{"view": view, "name": p.name}
            for view in ("front", "profile") for p in points_for(view, side, refs)]


def page_config(model, side: str, initial: Landmarks | None = None) -> dict[str, Any]:
    """What the page needs besides the photos: the steps, the points and the diagram.

    Parameters
    ----------
    model
        The base :class:`~festvis.model.ArticulatoryModel` (for the diagram).
    side
        ``"left"`` or ``"right"``: the side of the speaker the profile photo shows.
    initial
        Landmarks to start from (a file being corrected), or None.
    """
    from ..individualize.projections import neutral_points, project
    from ..individualize.reference import load_reference_points, resolve

    refs = load_reference_points()
    neutral = neutral_points(model)
    anchors = resolve(model, neutral, refs)
    mesh = model.render_from_points(neutral)
    step = max(1, len(mesh) // 1500)  # the head's outline, thinned
    diagram = {}
    for view in ("front", "profile"):
        diagram[view] = {
            "points": np.round(project(neutral, view), 2).tolist(),
            "mesh": np.round(project(mesh[::step], view), 2).tolist(),
            "refs": {p.name: np.round(project(anchors[p.name].position, view), 3).tolist()
                     for p in refs if p.in_view(view, side)},
        }
    points = [{"name": p.name, "label": p.label, "help": p.help, "views": list(p.views)}
              for p in refs]
    config: dict[str, Any] = {"points": points, "steps": _steps(refs, side), "side": side,
                              "diagram": diagram, "initial": None}
    if initial is not None:  # points this version does not ask for are left out
        doc = landmarks_to_json(initial)
        known = {view: {p.name for p in refs if p.in_view(view, side)}
                 for view in ("front", "profile")}
        config["initial"] = {
            view: {k: v for k, v in doc[view]["points"].items() if k in known[view]}
            for view in ("front", "profile")}
        config["initial"]["known_distance"] = doc.get("known_distance")
    return config


def make_saver(output: Path, front: Path, profile: Path, side: str
               ) -> Callable[[dict[str, Any]], str]:
    """A function that validates a document posted by the page and writes ``output``.

    The page posts ``{"front": {name: [x, y]}, "profile": {...}, "side": ...,
    "known_distance": {...}}``; the saver adds the format marker, the photos' names and
    sizes, validates it as a landmark file, and writes it atomically.
    """
    from ..individualize.reference import load_reference_points

    refs = load_reference_points()
    expected = {view: {p.name for p in refs if p.in_view(view, side)}
                for view in ("front", "profile")}
    sizes = {"front": image_size(front), "profile": image_size(profile)}

    def save(posted: dict[str, Any]) -> str:
        if not isinstance(posted, dict):
            raise InputError("the page sent something that is not a landmark object")
        doc: dict[str, Any] = {"format": FORMAT, "version": VERSION}
        for view, photo in (("front", front), ("profile", profile)):
            pts = posted.get(view, {})
            if not isinstance(pts, dict):
                raise InputError(f"'{view}' must map point names to [x, y]")
            unknown = sorted(set(pts) - expected[view])
            if unknown:
                raise InputError(f"unknown {view} reference point(s): {', '.join(unknown)}")
            doc[view] = {"image": photo.name, "size": list(sizes[view]), "points": pts}
        doc["profile"]["side"] = side
        if posted.get("known_distance") is not None:
            doc["known_distance"] = posted["known_distance"]
        lm = landmarks_from_json(json.loads(json.dumps(doc)), str(output))
        write_landmarks(output, lm)
        n_marked = len(lm.front.points) + len(lm.profile.points)
        n_total = len(expected["front"]) + len(expected["profile"])
        missing = n_total - n_marked
        note = f"; {missing} still to place" if missing else ""
        return f"Saved {n_marked} of {n_total} points to {output}{note}"

    return save
