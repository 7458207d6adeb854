"""Cameras: where the head is seen from, and how it is framed.

Model coordinates are in cm with the origin at the nose root, x towards the speaker's
left, y up and z forward out of the face (see the design card). The named views:

``front``
    the camera on the +z axis looking back at the face; the speaker's left (+x) is on
    the right of the image, as when facing a person.
``profile``
    the camera on the speaker's right (-x) looking towards +x; the face looks to the
    right of the image, so the image shows the ``(z, y)`` projection.
``three-quarter``
    halfway between the two: the camera 45 degrees round from the front towards the
    speaker's right.

:func:`frame_camera` places a perspective camera on one of these directions at the
distance at which the given bounds just fit the image (with a margin), which is how
festvis frames any head, generic or individualized, without magic numbers.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError

#: The named camera directions, as unit vectors from the target towards the eye.
VIEW_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "front": (0.0, 0.0, 1.0),
    "profile": (-1.0, 0.0, 0.0),
    "three-quarter": (-math.sqrt(0.5), 0.0, math.sqrt(0.5)),
}
VIEWS = tuple(VIEW_DIRECTIONS)


@dataclass(frozen=True)
class Camera:
    """A perspective pin-hole camera.

    Attributes
    ----------
    eye
        Camera position in model coordinates (cm).
    target
        The point looked at (cm).
    up
        Approximate up direction (unit-free); made orthogonal to the viewing direction.
    fov_y
        Vertical field of view in degrees.
    near, far
        Clipping distances from the eye in cm.
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 20.0
    near: float = 1.0
    far: float = 1000.0

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the camera's right, up and backward unit vectors (world coordinates)."""
        eye = np.asarray(self.eye, dtype=float)
        back = eye - np.asarray(self.target, dtype=float)
        norm = np.linalg.norm(back)
        if norm == 0:
            raise UsageError("camera eye and target coincide")
        back /= norm
        right = np.cross(np.asarray(self.up, dtype=float), back)
        if np.linalg.norm(right) < 1e-9:
            raise UsageError("camera up direction is parallel to the viewing direction")
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        return right, up, back

    def view_matrix(self) -> np.ndarray:
        """Return the 4x4 world-to-camera matrix (OpenGL convention: looking down -z)."""
        right, up, back = self.axes()
        eye = np.asarray(self.eye, dtype=float)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = right, up, back
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def pose(self) -> np.ndarray:
        """Return the 4x4 camera-to-world matrix (the camera's pose, as pyrender wants it)."""
        return np.linalg.inv(self.view_matrix())

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """Return the 4x4 OpenGL perspective projection for width/height ``aspect``."""
        f = 1.0 / math.tan(math.radians(self.fov_y) / 2.0)
        n, fa = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0] = f / aspect
        m[1, 1] = f
        m[2, 2] = (fa + n) / (n - fa)
        m[2, 3] = 2 * fa * n / (n - fa)
        m[3, 2] = -1.0
        return m

    def project(self, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Project world points (..., 3) to pixel coordinates (..., 2), origin top left.

        ``size`` is (width, height) in pixels. Pixel centres are at half-integers, as in
        OpenGL rasterization, so the result indexes the rendered frame directly.
        """
        width, height = size
        pts = np.asarray(points, dtype=float)
        hom = np.concatenate([pts, np.ones((*pts.shape[:-1], 1))], axis=-1)
        clip = hom @ (self.projection_matrix(width / height) @ self.view_matrix()).T
        ndc = clip[..., :2] / clip[..., 3:4]
        x = (ndc[..., 0] + 1.0) * 0.5 * width
        y = (1.0 - ndc[..., 1]) * 0.5 * height
        return np.stack([x, y], axis=-1)


def view_direction(view: str) -> np.ndarray:
    """Return the unit vector from the target towards the eye for a named view."""
    try:
        return np.asarray(VIEW_DIRECTIONS[view], dtype=float)
    except KeyError:
        raise UsageError(f"unknown view {view!r}; expected one of: {', '.join(VIEWS)}") from None


def frame_camera(bounds: np.ndarray, view: str = "front", size: tuple[int, int] = (640, 480),
                 *, fov_y: float = 20.0, margin: float = 0.1) -> Camera:
    """Place a camera so that an axis-aligned box fills the image.

    Parameters
    ----------
    bounds
        (2, 3) array: minimum and maximum corner of the box to frame, in cm (e.g. the
        model's vertices over all its visemes, so that no frame clips the jaw).
    view
        One of :data:`VIEWS`.
    size
        Image (width, height) in pixels; the aspect ratio decides whether width or
        height limits the distance.
    fov_y
        Vertical field of view in degrees. Narrow (20) gives a portrait-lens look.
    margin
        Free border as a fraction of the image half-size on the limiting side.

    Returns
    -------
    Camera
        Looking at the box centre from the named direction, at the smallest distance at
        which all eight corners project inside the image shrunk by ``margin``.
    """
    bounds = np.asarray(bounds, dtype=float)
    if bounds.shape != (2, 3) or not np.all(np.isfinite(bounds)):
        raise UsageError("framing bounds must be a finite (2, 3) array of min and max corners")
    width, height = size
    if width <= 0 or height <= 0:
        raise UsageError(f"image size must be positive, got {width}x{height}")
    direction = view_direction(view)
    center = bounds.mean(axis=0)
    probe = Camera(eye=tuple(center + direction), target=tuple(center), fov_y=fov_y)
    right, up, back = probe.axes()
    corners = np.array([[bounds[i, 0], bounds[j, 1], bounds[k, 2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)]) - center
    cx, cy, cz = corners @ right, corners @ up, corners @ back
    tan_y = math.tan(math.radians(fov_y) / 2.0) * (1.0 - margin)
    tan_x = tan_y * width / height
    # a corner at camera depth (d - cz) fits when |cx| <= tan_x (d - cz)
    distance = float(max(np.max(np.abs(cx) / tan_x + cz), np.max(np.abs(cy) / tan_y + cz)))
    extent = float(np.linalg.norm(bounds[1] - bounds[0]))
    distance = max(distance, 1e-3 + float(np.max(cz)))
    eye = center + direction * distance
    # the box lies within extent/2 of its centre: clip planes just outside it
    near = max(0.01 * distance, distance - extent)
    far = distance + extent
    return Camera(eye=tuple(eye), target=tuple(center), fov_y=fov_y, near=near, far=far)


#: Cameras fitted to point sets, by (kind, points' digest, settings): fitting bisects over
#: every vertex of the head in all its visemes (a quarter of a million points for the
#: MakeHuman head, about 0.1 s), which every render and every batch item would
#: otherwise repeat for the same head. A few entries (heads x views x sizes in use).
_FITS: OrderedDict[tuple, Camera] = OrderedDict()
_FITS_SIZE = 16
_FITS_LOCK = threading.Lock()  # Dask workers render in threads


def _remembered(kind: str, points: np.ndarray, settings: tuple,
                fit: Callable[[np.ndarray], Camera]) -> Camera:
    """``fit(points)``, or the camera fitted before to the same points and settings.

    The points are keyed by the SHA-256 of their bytes (about 4 ms for the MakeHuman
    head's framing points; SHA-256 is the fastest of hashlib's digests where the CPU has
    SHA instructions), so an equal array from anywhere finds the camera; the cameras are
    immutable.
    """
    pts = np.ascontiguousarray(points, dtype=float)
    digest = hashlib.sha256(pts.reshape(-1).view(np.uint8)).digest()
    key = (kind, pts.shape, digest, settings)
    with _FITS_LOCK:
        camera = _FITS.get(key)
        if camera is not None:
            _FITS.move_to_end(key)
            return camera
    camera = fit(pts)
    with _FITS_LOCK:
        _FITS[key] = camera
        while len(_FITS) > _FITS_SIZE:
            _FITS.popitem(last=False)
    return camera


def _centred_shift(u: np.ndarray, depth: np.ndarray) -> tuple[float, float]:
    """(shift, half-angle) that centres points (coordinate ``u``, depth ``depth``) in view.

    The camera moves by ``shift`` along the image axis; a point's tangent from the optical
    axis is then ``(u - shift) / depth``. The shift is the one at which the leftmost and
    rightmost tangents are equal and opposite (found by bisection: each side's extreme is
    monotone in the shift); the half-angle is that tangent.
    """
    lo, hi = float(u.min()) - 1.0, float(u.max()) + 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        t = (u - mid) / depth
        if t.max() + t.min() > 0:
            lo = mid
        else:
            hi = mid
    t = (u - 0.5 * (lo + hi)) / depth
    return 0.5 * (lo + hi), float(t.max())


def fit_points_camera(points: np.ndarray, view: str = "front",
                      size: tuple[int, int] = (640, 480), *, fov_y: float = 20.0,
                      margin: float = 0.1) -> Camera:
    """A camera from a named view in which ``points`` just fit, centred in the image.

    Unlike :func:`frame_camera` (which fits the corners of a box round the box's centre),
    this fits the points themselves and centres their projection: a face seen at
    three-quarter view is centred on what shows, not on a box corner in front of the ear.

    Parameters
    ----------
    points
        (N, 3) cm, e.g. the render vertices of the face over all visemes.
    view, size, fov_y, margin
        As for :func:`frame_camera`: the free border is ``margin`` of the image half-size
        on the limiting side.
    """
    return _remembered("points", points, (view, tuple(size), fov_y, margin),
                       lambda pts: _fit_points_camera(pts, view, size, fov_y, margin))


def _fit_points_camera(points: np.ndarray, view: str, size: tuple[int, int], fov_y: float,
                       margin: float) -> Camera:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) == 0 or not np.all(np.isfinite(pts)):
        raise UsageError("framing points must be a non-empty finite (N, 3) array")
    width, height = size
    direction = view_direction(view)
    centre = pts.mean(axis=0)
    probe = Camera(eye=tuple(centre + direction), target=tuple(centre), fov_y=fov_y)
    right, up, back = probe.axes()
    rel = pts - centre
    u, w, c = rel @ right, rel @ up, rel @ back
    tan_y = math.tan(math.radians(fov_y) / 2.0) * (1.0 - margin)
    tan_x = tan_y * width / height
    # smallest distance (eye to centre along the view) at which both axes fit, by bisection
    lo, hi = float(c.max()) + 1e-3, float(c.max()) + 10.0 * (np.ptp(u) + np.ptp(w) + 1.0)
    for _ in range(60):
        d = 0.5 * (lo + hi)
        _, tx = _centred_shift(u, d - c)
        _, ty = _centred_shift(w, d - c)
        if tx <= tan_x and ty <= tan_y:
            hi = d
        else:
            lo = d
    d = hi
    a, _ = _centred_shift(u, d - c)
    b, _ = _centred_shift(w, d - c)
    eye = centre + d * back + a * right + b * up
    target = eye - d * back
    extent = float(np.linalg.norm(np.ptp(pts, axis=0)))
    return Camera(eye=tuple(eye), target=tuple(target), fov_y=fov_y,
                  near=max(0.01 * d, d - float(c.max()) - extent), far=d + extent)


def shoulders_camera(head: np.ndarray, head_width: float, view: str = "front",
                     size: tuple[int, int] = (640, 480), *, share: float = 0.45,
                     fov_y: float = 20.0, top_margin: float = 0.05) -> Camera:
    """Head-and-shoulders framing for speech: the head at a set share of the frame width.

    The camera stands at the distance at which a head ``head_width`` cm wide (ear to ear,
    seen from the front) spans ``share`` of the image width, the same distance in every
    view, so the face has one size whatever the view; it is shifted so that the head's
    projection is centred across the image and its top lies ``top_margin`` of the image
    half-height below the top edge. Whatever the mesh has below the head (neck,
    shoulders) fills the rest of the frame.

    Parameters
    ----------
    head
        (N, 3) cm: the vertices of the head proper (over all visemes).
    head_width
        Ear-to-ear width in cm (the x extent of ``head``).
    """
    return _remembered("shoulders", head, (head_width, view, tuple(size), share, fov_y,
                                            top_margin),
                       lambda pts: _shoulders_camera(pts, head_width, view, size, share, fov_y,
                                                     top_margin))


def _shoulders_camera(head: np.ndarray, head_width: float, view: str, size: tuple[int, int],
                      share: float, fov_y: float, top_margin: float) -> Camera:
    pts = np.asarray(head, dtype=float).reshape(-1, 3)
    if len(pts) == 0 or not np.all(np.isfinite(pts)) or not head_width > 0:
        raise UsageError("head-and-shoulders framing needs head vertices and a positive width")
    if not 0.0 < share < 1.0:
        raise UsageError(f"the head's share of the frame width must be in (0, 1), got {share}")
    width, height = size
    direction = view_direction(view)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    probe = Camera(eye=tuple(centre + direction), target=tuple(centre), fov_y=fov_y)
    right, up, back = probe.axes()
    rel = pts - centre
    u, w, c = rel @ right, rel @ up, rel @ back
    tan_y = math.tan(math.radians(fov_y) / 2.0)
    tan_x = tan_y * width / height
    d = head_width / (2.0 * tan_x * share)
    d = max(d, float(c.max()) + 1e-3)
    depth = d - c
    a, _ = _centred_shift(u, depth)
    # the top: the highest tangent (w - b) / depth equals tan_y (1 - top_margin)
    lo, hi = float(w.min()) - 10.0 * d, float(w.max())
    goal = tan_y * (1.0 - top_margin)
    for _ in range(60):
        b = 0.5 * (lo + hi)
        if ((w - b) / depth).max() > goal:
            lo = b
        else:
            hi = b
    b = hi
    eye = centre + d * back + a * right + b * up
    target = eye - d * back
    return Camera(eye=tuple(eye), target=tuple(target), fov_y=fov_y,
                  near=max(0.01 * d, 0.5 * d), far=2.0 * d + 200.0)
