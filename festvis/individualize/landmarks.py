"""The landmark file: where the reference points lie in the frontal and the profile photo.

Format (JSON, written by ``festvis annotate``, read by ``festvis individualize``)::

    {
      "format": "festvis-landmarks",
      "version": 1,
      "front":   {"image": "front.png", "size": [640, 480],
                  "points": {"nose_root": [320.0, 180.5], "nose_tip": [321.2, 240.0], ...}},
      "profile": {"image": "profile.png", "size": [640, 480], "side": "right",
                  "points": {"nose_root": [300.0, 181.0], ...}},
      "known_distance": {"view": "front", "from": "eye_outer_left", "to": "eye_outer_right",
                         "cm": 9.6}
    }

Image points are in pixels of the photo as stored: origin at the top-left corner, x to
the right, y down, pixel centres at half-integers (so the centre of the top-left pixel
is ``[0.5, 0.5]``). ``side`` says which side of the speaker the profile photo shows:
``"right"`` (camera on the speaker's right, the face looks to the right of the image)
or ``"left"`` (the face looks to the left). ``known_distance`` is optional: a distance
in cm between two reference points marked in one view (a ruler held to the face, or
a measured interpupillary distance); without it the scale comes from the base model
(see :func:`to_model_units`). ``image`` is informational (the file name the points
were marked on); ``size`` is checked against the photo given to ``individualize``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..fields import parse_number
from ..fileio import read_input_bytes, write_text_atomic

FORMAT = "festvis-landmarks"
VERSION = 1
VIEWS = ("front", "profile")
SIDES = ("left", "right")


@dataclass(frozen=True)
class ViewLandmarks:
    """The reference points marked in one photo.

    Attributes
    ----------
    size
        (width, height) of the photo in pixels.
    points
        Reference-point name -> (x, y) pixel position (origin top left, y down).
    image
        The photo's file name, as recorded by the annotation tool (informational).
    """

    size: tuple[int, int]
    points: dict[str, tuple[float, float]]
    image: str | None = None


@dataclass(frozen=True)
class KnownDistance:
    """A distance in cm between two reference points marked in ``view``."""

    view: str
    start: str
    end: str
    cm: float


@dataclass(frozen=True)
class Landmarks:
    """A landmark file: the frontal and the profile photo's reference points.

    Attributes
    ----------
    front, profile
        The points of each photo.
    side
        ``"left"`` or ``"right"``: the side of the speaker the profile photo shows.
    known_distance
        Optional scale reference.
    source
        The file this was read from (for error messages), if any.
    """

    front: ViewLandmarks
    profile: ViewLandmarks
    side: str = "right"
    known_distance: KnownDistance | None = None
    source: str | None = field(default=None, compare=False)

    def view(self, name: str) -> ViewLandmarks:
        """The landmarks of view ``"front"`` or ``"profile"``."""
        return self.front if name == "front" else self.profile


# ---------------------------------------------------------------------- reading
def _fail(path: str | None, message: str, line: int | None = None) -> InputError:
    return InputError(message, file=path, line=line)


def _view_from_json(obj: Any, view: str, path: str | None) -> tuple[ViewLandmarks, str | None]:
    if not isinstance(obj, dict):
        raise _fail(path, f"'{view}' must be an object with 'size' and 'points'")
    size = obj.get("size")
    if (not isinstance(size, list) or len(size) != 2
            or not all(isinstance(s, int) and not isinstance(s, bool) and s > 0 for s in size)):
        raise _fail(path, f"'{view}.size' must be [width, height] in whole pixels, "
                          f"got {json.dumps(size)}")
    pts = obj.get("points")
    if not isinstance(pts, dict):
        raise _fail(path, f"'{view}.points' must be an object: name -> [x, y] in pixels")
    points: dict[str, tuple[float, float]] = {}
    for name, xy in pts.items():
        where = f"'{view}.points.{name}'"
        if not isinstance(xy, list) or len(xy) != 2:
            raise _fail(path, f"{where} must be [x, y] in pixels, got {json.dumps(xy)}")
        x, y = (parse_number(v, where, file=path, text=False) for v in xy)
        if not (0.0 <= x <= size[0] and 0.0 <= y <= size[1]):
            raise _fail(path, f"{where} = [{x:g}, {y:g}] lies outside the {size[0]}x{size[1]} "
                              "image")
        points[str(name)] = (x, y)
    image = obj.get("image")
    if image is not None and not isinstance(image, str):
        raise _fail(path, f"'{view}.image' must be a file name")
    side = obj.get("side")
    return ViewLandmarks((size[0], size[1]), points, image), side


def landmarks_from_json(data: Any, path: str | None = None) -> Landmarks:
    """Validate a parsed landmark document and return :class:`Landmarks`.

    Raises
    ------
    InputError
        Naming ``path`` and what is wrong.
    """
    if not isinstance(data, dict):
        raise _fail(path, "a landmark file must hold a JSON object")
    if data.get("format") != FORMAT:
        raise _fail(path, f"not a festvis landmark file (expected \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise _fail(path, f"landmark file version {data.get('version')!r} is not supported "
                          f"(this festvis reads version {VERSION})")
    for view in VIEWS:
        if view not in data:
            raise _fail(path, f"the landmark file has no '{view}' view")
    front, _ = _view_from_json(data["front"], "front", path)
    profile, side = _view_from_json(data["profile"], "profile", path)
    side = "right" if side is None else side
    if side not in SIDES:
        raise _fail(path, f"'profile.side' must be \"left\" or \"right\", got {json.dumps(side)}")
    known = None
    kd = data.get("known_distance")
    if kd is not None:
        if not isinstance(kd, dict):
            raise _fail(path, "'known_distance' must be an object with view, from, to, cm")
        view = kd.get("view")
        if view not in VIEWS:
            raise _fail(path, f"'known_distance.view' must be \"front\" or \"profile\", "
                              f"got {json.dumps(view)}")
        start, end = kd.get("from"), kd.get("to")
        marked = (front if view == "front" else profile).points
        for key, name in (("from", start), ("to", end)):
            if not isinstance(name, str) or name not in marked:
                raise _fail(path, f"'known_distance.{key}' must name a point marked in the "
                                  f"{view} photo, got {json.dumps(name)}")
        if start == end:
            raise _fail(path, "'known_distance' needs two different points")
        cm = parse_number(kd.get("cm"), "'known_distance.cm'", file=path, text=False)
        if cm <= 0:
            raise _fail(path, f"'known_distance.cm' must be positive, got {cm:g}")
        if np.hypot(*np.subtract(marked[start], marked[end])) < 1.0:
            raise _fail(path, f"'known_distance' points {start} and {end} are less than a pixel "
                              "apart")
        known = KnownDistance(view, start, end, cm)
    return Landmarks(front, profile, side, known, path)


def read_landmarks(path: str | os.PathLike[str]) -> Landmarks:
    """Read and validate a landmark file.

    Raises
    ------
    InputError
        If the file is missing, not JSON (with the line of the syntax error), or not a
        valid landmark file.
    """
    p = Path(path)
    raw = read_input_bytes(p, "json")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise _fail(str(p), "a landmark file must be UTF-8 JSON text") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _fail(str(p), f"not valid JSON: {exc.msg} (column {exc.colno})", exc.lineno) \
            from None
    except RecursionError:
        raise _fail(str(p), "not valid JSON: nested too deeply") from None
    return landmarks_from_json(data, str(p))


def landmarks_to_json(lm: Landmarks) -> dict[str, Any]:
    """The JSON document of ``lm`` (see the module docstring)."""
    def view(v: ViewLandmarks, extra: dict[str, Any]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if v.image is not None:
            out["image"] = v.image
        out["size"] = [int(v.size[0]), int(v.size[1])]
        out.update(extra)
        out["points"] = {k: [round(float(x), 3), round(float(y), 3)]
                         for k, (x, y) in v.points.items()}
        return out

    doc: dict[str, Any] = {"format": FORMAT, "version": VERSION,
                           "front": view(lm.front, {}),
                           "profile": view(lm.profile, {"side": lm.side})}
    if lm.known_distance is not None:
        kd = lm.known_distance
        doc["known_distance"] = {"view": kd.view, "from": kd.start, "to": kd.end, "cm": kd.cm}
    return doc


def write_landmarks(path: str | os.PathLike[str], lm: Landmarks) -> None:
    """Write ``lm`` as a landmark file, atomically."""
    write_text_atomic(path, json.dumps(landmarks_to_json(lm), indent=2) + "\n")


# ---------------------------------------------------------------------- scaling
@dataclass(frozen=True)
class ScaledLandmarks:
    """Reference points in model units: cm, origin at the nose root.

    Attributes
    ----------
    front
        name -> (x, y) in cm (the frontal projection).
    profile
        name -> (z, y) in cm (the profile projection).
    scale
        view -> cm per pixel.
    scale_source
        view -> how its scale was found (``"known distance"``, ``"from the front photo"``,
        ``"from the base model"``...).
    origin_px
        view -> (x, y) pixel position of the nose root in that photo.
    flip
        view -> +1 or -1: the sign of the model's horizontal axis in the image (-1 for a
        left profile, whose face looks to the left).
    """

    front: dict[str, np.ndarray]
    profile: dict[str, np.ndarray]
    scale: dict[str, float]
    scale_source: dict[str, str]
    origin_px: dict[str, tuple[float, float]]
    flip: dict[str, float]

    def to_pixels(self, view: str, proj: np.ndarray) -> np.ndarray:
        """Pixel positions (..., 2) in ``view``'s photo of projected model points (..., 2) cm."""
        p = np.asarray(proj, dtype=float)
        s, (ox, oy), f = self.scale[view], self.origin_px[view], self.flip[view]
        return np.stack([ox + f * p[..., 0] / s, oy - p[..., 1] / s], axis=-1)


ORIGIN = "nose_root"


def _offsets(v: ViewLandmarks, view: str, side: str, path: str | None) -> dict[str, np.ndarray]:
    """Pixel offsets from the nose root, turned to model axes (still in pixels)."""
    if ORIGIN not in v.points:
        raise _fail(path, f"the {view} photo has no '{ORIGIN}' point (the origin)")
    ox, oy = v.points[ORIGIN]
    flip = -1.0 if (view == "profile" and side == "left") else 1.0
    return {k: np.array([flip * (x - ox), -(y - oy)]) for k, (x, y) in v.points.items()}


def _scale_to(q: dict[str, np.ndarray], ref: dict[str, np.ndarray], axis: int | None) -> float:
    """Least-squares s with s q ≈ ref over common names (all axes, or one axis)."""
    common = sorted((set(q) & set(ref)) - {ORIGIN})
    if not common:
        return float("nan")
    a = np.array([q[k] for k in common])
    b = np.array([ref[k] for k in common])
    if axis is not None:
        a, b = a[:, axis], b[:, axis]
    den = float(np.sum(a * a))
    return float(np.sum(a * b) / den) if den > 0 else float("nan")


def to_model_units(lm: Landmarks, base_front: dict[str, np.ndarray],
                   base_profile: dict[str, np.ndarray]) -> ScaledLandmarks:
    """Scale the image points to cm with the origin at the nose root (paper section 3.1).

    The scale of each photo (cm per pixel) is found, in this order of preference:

    1. from ``known_distance``, for the view it was marked in;
    2. for the other view, from the vertical (y) positions of the points marked in
       both photos, matched in least squares to the first view's (a head is as tall
       in both photos);
    3. without a known distance, the frontal scale is the least-squares fit of the
       marked points to the base model's projected reference points (the person is
       assumed as large as the base head), and the profile follows by rule 2.

    Parameters
    ----------
    lm
        The landmark file.
    base_front, base_profile
        name -> (2,) the base model's projected reference points, cm.

    Raises
    ------
    InputError
        If a scale cannot be found (too few points in common).
    """
    path = lm.source
    q = {view: _offsets(lm.view(view), view, lm.side, path) for view in VIEWS}
    base = {"front": base_front, "profile": base_profile}
    scale: dict[str, float] = {}
    source: dict[str, str] = {}
    kd = lm.known_distance
    if kd is not None:
        pts = lm.view(kd.view).points
        scale[kd.view] = kd.cm / float(np.hypot(*np.subtract(pts[kd.start], pts[kd.end])))
        source[kd.view] = f"known distance {kd.start}-{kd.end} = {kd.cm:g} cm"
    else:
        s = _scale_to(q["front"], base["front"], None)
        if not (s > 0):
            raise _fail(path, "cannot scale the front photo: mark at least one reference point "
                              "besides the nose root, or give known_distance")
        scale["front"] = s
        source["front"] = "least-squares fit to the base model"
    first = next(iter(scale))
    other = "profile" if first == "front" else "front"
    known_y = {k: v * scale[first] for k, v in q[first].items()}
    s = _scale_to(q[other], known_y, axis=1)
    if s > 0:
        scale[other] = s
        source[other] = f"heights of the points common with the {first} photo"
    else:
        s = _scale_to(q[other], base[other], None)
        if not (s > 0):
            raise _fail(path, f"cannot scale the {other} photo: it shares no reference point "
                              f"(besides the nose root) with the {first} photo")
        scale[other] = s
        source[other] = "least-squares fit to the base model"
    front = {k: v * scale["front"] for k, v in q["front"].items()}
    profile = {k: v * scale["profile"] for k, v in q["profile"].items()}
    origin = {view: lm.view(view).points[ORIGIN] for view in VIEWS}
    flip = {"front": 1.0, "profile": -1.0 if lm.side == "left" else 1.0}
    return ScaledLandmarks(front, profile, scale, source, origin, flip)
