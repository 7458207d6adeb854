"""Reference points found automatically: ``festvis individualize FRONT [PROFILE] --auto``.

The frontal points come from the face mesh (:mod:`~festvis.individualize.facemesh`):
each feature reference point is a fixed combination of the mesh points around its
anatomical vertex (:data:`MESH_VERTEX`), FITTED on renders of the bundled head so that
it lands on that head's reference vertex (:func:`mesh_point_table`,
``scripts/fit_mesh_points.py``). The outline ("edge") points come from the head's
silhouette where the photo's background is plain (:func:`silhouette`: the edge nearest
to where the base head, laid onto the feature points, puts them), else from the face
mesh's outline (the cheeks at the mouth) or from that laid-on base head (the top and
sides of the head, the neck).

The profile points: without a profile photo (the usual phone photo), from the base head
scaled to the person (depth = the base head's depth times the person's size relative
to it; heights follow the frontal photo), and the notes say so. With a profile photo
on a plain background, from its silhouette (:func:`profile_from_silhouette`); on a busy
background festvis asks for ``festvis annotate`` (which opens with the frontal points
placed).

Expressions: people smile and show teeth. :func:`mouth_state` measures the inner-lip
gap, the mouth's width and the lift of its corners against the base head's rest
proportions; when the mouth is open or smiling, :func:`neutralize` fits the base model's
articulation to that expression (the paper neutralizes the base model to the photo) and
takes its motion off the mouth's reference points, so that the individualized head is
built in its rest shape; the texture of the lips is then taken from where the lips lie
in the photo, through the same fitted pose.

Units: photo pixels (origin top left, y down) and cm (model axes), as in
:mod:`~festvis.individualize.landmarks`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import InputError, ModelError
from ..model.generic.ramps import smoothstep
from .facemesh import FaceMesh, find_face_mesh
from .landmarks import KnownDistance, Landmarks, ViewLandmarks
from .projections import neutral_points, project, rest_alpha
from .reference import points_for

#: Face-mesh vertex (MediaPipe's 468-point topology) nearest by anatomy to each frontal
#: feature point: the centre of its fitted combination (:func:`mesh_point_table`).
#: 8 is on the nose bridge at the height of the upper eyelid creases (the sellion;
#: 168 lies at the eye corners' height), 4 the nose tip, 98/327 the wings' outer base,
#: 33/133/362/263 the eye corners, 61/291 the lip corners, 0/17 the outer lip
#: midpoints, 152 the menton.
MESH_VERTEX = {
    "nose_root": 8, "nose_tip": 4,
    "eye_outer_left": 263, "eye_outer_right": 33,
    "eye_inner_left": 362, "eye_inner_right": 133,
    "nose_wing_left": 327, "nose_wing_right": 98,
    "lip_corner_left": 291, "lip_corner_right": 61,
    "upper_lip": 0, "lower_lip": 17, "chin": 152,
}
#: The fitted combinations of mesh points (see :func:`mesh_point_table`).
MESH_POINTS_FILE = Path(__file__).with_name("mesh_points.toml")
#: Inner lip midpoints (upper, lower) and the face outline of the mesh.
INNER_LIPS = (13, 14)
FACE_OVAL = (10, 338, 297, 332, 284, 251, 389, 356, 454, 323, 361, 288, 397, 365, 379, 378,
             400, 377, 152, 148, 176, 149, 150, 136, 172, 58, 132, 93, 234, 127, 162, 21, 54,
             103, 67, 109)
#: Model points of the mouth measures (the bundled head's landmark names).
MOUTH_POINTS = ("lip_upper_inner_mid", "lip_lower_inner_mid", "lip_corner_left",
                "lip_corner_right")
#: The background is "plain" when its border pixels vary by less than this (RGB std).
PLAIN_STD = 18.0
#: A pixel belongs to the background within this RGB distance of the border's colour.
BACKGROUND_DIST = 40.0
#: Thresholds of :func:`mouth_state` (cm at the person's scale; ratios).
OPEN_GAP_CM = 0.25
SMILE_WIDTH = 1.08
SMILE_LIFT_CM = 0.3
#: The reference points an expression moves (the rest follow through DFFD).
NEUTRALIZED = ("lip_corner_left", "lip_corner_right", "upper_lip", "lower_lip", "chin")
#: Parameters fitted to an expression (the larynx and jaw advance are left at rest).
EXPRESSION_PARAMS = ("jaw1", "lips1", "lips2", "lips3")


@dataclass(frozen=True)
class MouthState:
    """The expression in the frontal photo.

    Attributes
    ----------
    gap_cm
        Inner-lip gap (upper to lower inner lip midpoint), cm.
    width_ratio
        Mouth width over the width expected at rest (the base head's mouth width
        relative to its outer eye corners, times the person's).
    lift_cm
        How far the lip corners lie above the line between the inner lip midpoints, cm,
        beyond the base head's rest (positive: raised, as in a smile).
    open, smiling
        The verdicts.
    """

    gap_cm: float
    width_ratio: float
    lift_cm: float
    open: bool
    smiling: bool

    @property
    def neutral(self) -> bool:
        """Neither open nor smiling."""
        return not (self.open or self.smiling)


@dataclass(frozen=True, eq=False)
class AutoLandmarks:
    """What :func:`auto_landmarks` found.

    Attributes
    ----------
    landmarks
        The reference points (neutralized) of both views, as a landmark file holds them.
    mesh
        The face mesh of the frontal photo.
    mouth
        The expression found in it.
    photo_alpha
        (6,) the base model's parameters fitted to that expression (the rest position
        when neutral): the pose the texture is taken in.
    profile_photo
        The profile photo, or (without one) a blank image of the size the base-head
        profile points were laid out in.
    has_profile
        Whether a profile photo was given.
    sources
        Reference-point name -> where it came from (``"face mesh"``, ``"silhouette"``...).
    notes
        Sentences for the user.
    """

    landmarks: Landmarks
    mesh: FaceMesh
    mouth: MouthState
    photo_alpha: np.ndarray
    profile_photo: np.ndarray
    has_profile: bool
    sources: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class MeshPoint:
    """A frontal feature point as a fixed combination of face-mesh points.

    point = sum_k weights[k] mesh[vertices[k]] + depth * e * forward, with ``e`` the
    outer-eye distance (px) and ``forward`` the image projection of the face's forward
    direction (:func:`face_forward`): ``depth`` (outer-eye distances, negative behind)
    is how far in front of the mesh's surface the point lies, which shows as an offset
    when the head is turned or tilted.
    """

    vertices: tuple[int, ...]
    weights: tuple[float, ...]
    depth: float = 0.0


@cache
def mesh_point_table(path: Path = MESH_POINTS_FILE) -> dict[str, MeshPoint]:
    """Each frontal feature point as a :class:`MeshPoint`.

    The weights sum to 1 (an affine combination: it follows the mesh under any shift,
    rotation or scaling of the photo). They are FITTED, not anatomical: written by
    ``scripts/fit_mesh_points.py`` from training renders of the bundled (MakeHuman) head
    (randomly deformed, posed, tinted and lit), each point's anatomical vertex
    (:data:`MESH_VERTEX`, the first) plus its nearest mesh neighbours with small ridge-
    regularized weights; the script prints the figures on separate test renders. They
    move each point from MediaPipe's definition (trained on real faces) to the bundled
    head's reference vertex (by up to 5 mm on the astronaut photo). Without the file:
    the anatomical vertex alone.
    """
    if not path.is_file():
        return {n: MeshPoint((k,), (1.0,)) for n, k in MESH_VERTEX.items()}
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    out = {}
    for name in MESH_VERTEX:
        entry = data[name]
        verts = tuple(int(v) for v in entry["vertices"])
        weights = tuple(float(w) for w in entry["weights"])
        if len(verts) != len(weights) or abs(sum(weights) - 1.0) > 1e-3:
            raise ModelError(f"mesh point {name}: the weights must match the vertices and "
                             "sum to 1", file=path)
        out[name] = MeshPoint(verts, weights, float(entry.get("depth", 0.0)))
    return out


def face_forward(points: np.ndarray) -> np.ndarray:
    """(2,) the image x, y of the unit normal of the face mesh (towards the camera).

    The least-variance axis of the mesh's 3D points (x, y px and the model's relative
    depth z, negative towards the camera): about (0, 0) for a frontal face, (sin yaw,
    -sin pitch) roughly for a turned one.
    """
    p = np.asarray(points, dtype=float)
    c = p - p.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    n = vt[2] if vt[2][2] < 0 else -vt[2]
    return n[:2]


#: A fitted table applies to a base head whose frontal feature points (cm) lie within this
#: RMS of those it was fitted for (its ``[fitted_for]`` section).
FITTED_FOR_MM = 1.0


@cache
def _fitted_for(path: Path = MESH_POINTS_FILE) -> dict[str, np.ndarray]:
    """The frontal feature points (x, y) cm of the head the table was fitted for."""
    if not path.is_file():
        return {}
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    return {n: np.asarray(v, dtype=float) for n, v in data.get("fitted_for", {}).items()}


def table_for(base_front: dict[str, np.ndarray], path: Path = MESH_POINTS_FILE
              ) -> tuple[dict[str, MeshPoint], str | None]:
    """The mesh-point table for a base head with frontal projections ``base_front`` (cm).

    The fitted table when its head's feature points lie within :data:`FITTED_FOR_MM`
    (RMS) of this one's, else the anatomical vertices alone and a note saying why (a
    fit learns where one head's reference vertices lie relative to the mesh).
    """
    anatomical = {n: MeshPoint((k,), (1.0,)) for n, k in MESH_VERTEX.items()}
    ref = _fitted_for(path)
    if not ref or any(n not in base_front for n in ref):
        return anatomical, ("no fitted face-mesh combinations for this head: the anatomical "
                            "mesh vertices are used")
    d = np.array([np.subtract(base_front[n], ref[n]) for n in ref]) * 10.0
    rms = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
    if rms > FITTED_FOR_MM:
        return anatomical, (f"the face-mesh combinations were fitted for another base head "
                            f"(its feature points {rms:.1f} mm RMS from this one's): the "
                            "anatomical mesh vertices are used (scripts/fit_mesh_points.py "
                            "fits the bundled head)")
    return mesh_point_table(path), None


def mesh_reference_points(mesh: FaceMesh, table: dict[str, MeshPoint] | None = None
                          ) -> dict[str, np.ndarray]:
    """The frontal feature points (x, y) px of ``table`` (:func:`mesh_point_table`) on
    ``mesh``."""
    pts = mesh.points
    eye = float(np.hypot(*(pts[263, :2] - pts[33, :2])))
    fwd = face_forward(pts)
    table = mesh_point_table() if table is None else table
    return {n: np.tensordot(np.asarray(m.weights), pts[list(m.vertices), :2], axes=(0, 0))
            + m.depth * eye * fwd for n, m in table.items()}


# ------------------------------------------------------------------ silhouette
def silhouette(image: np.ndarray) -> np.ndarray | None:
    """The foreground mask (H, W) bool of a photo on a plain background, else None.

    The background colour is the median of the top and side borders (the bottom is
    often the shoulders); "plain" means those border pixels vary by less than
    :data:`PLAIN_STD`. The background is what lies within :data:`BACKGROUND_DIST` of
    that colour and is connected to the border; everything else is the person.
    """
    from scipy import ndimage

    img = np.asarray(image, dtype=float)[:, :, :3]
    h, w = img.shape[:2]
    b = max(2, min(h, w) // 100)
    border = np.concatenate([img[:b].reshape(-1, 3), img[:, :b].reshape(-1, 3),
                             img[:, -b:].reshape(-1, 3)])
    if float(np.mean(np.std(border, axis=0))) > PLAIN_STD:
        return None
    colour = np.median(border, axis=0)
    near = np.linalg.norm(img - colour, axis=2) < BACKGROUND_DIST
    labels, _ = ndimage.label(near)
    edge = np.unique(np.concatenate([labels[0], labels[:, 0], labels[:, -1]]))
    background = np.isin(labels, edge[edge > 0])
    fg = ndimage.binary_fill_holes(~background)
    if fg.mean() < 0.02 or fg.mean() > 0.95:
        return None
    return fg


def _row_extent(mask: np.ndarray, y: float, near_x: float) -> tuple[float, float] | None:
    """Left and right edge (px) of the foreground run through ``near_x`` on row ``y``."""
    h, w = mask.shape
    r = int(np.clip(math.floor(y), 0, h - 1))
    row = mask[r]
    c = int(np.clip(math.floor(near_x), 0, w - 1))
    if not row[c]:
        return None
    left = c
    while left > 0 and row[left - 1]:
        left -= 1
    right = c
    while right < w - 1 and row[right + 1]:
        right += 1
    return float(left), float(right + 1)


# ------------------------------------------------------------------ base head fit
def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity dst ≈ s R src + t (2D, no reflection): (s, R, t)."""
    ms, md = src.mean(0), dst.mean(0)
    a, b = src - ms, dst - md
    u, sv, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    r = u @ np.diag([1.0, d]) @ vt
    s = float((sv * [1.0, d]).sum() / np.sum(a * a))
    return s, r, md - s * r @ ms


def _base_to_front_px(base_front: dict[str, np.ndarray], found: dict[str, np.ndarray]):
    """The map of base frontal cm (x, y) to photo px that lays the base on ``found``.

    A least-squares similarity over the feature points, then a height correction: the
    found points' heights in the base frame, less the base's, averaged over each
    left/right pair, interpolated piecewise linearly in the base head's height (held
    constant beyond the highest and lowest), so that a point between two features
    (the cheek outline at the mouth, the neck below the chin) keeps its place between
    them on a face whose proportions differ from the base head's.
    """
    names = [n for n in MESH_VERTEX if n in found and n in base_front]
    src = np.array([[base_front[n][0], -base_front[n][1]] for n in names])  # y down
    dst = np.array([found[n] for n in names])
    s, r, t = _similarity(src, dst)
    back = (dst - t) @ r / s  # found points in the base frame (y down)
    groups: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        groups.setdefault(n.removesuffix("_left").removesuffix("_right"), []).append(i)
    ys = np.array([src[g, 1].mean() for g in groups.values()])
    res = np.array([(back[g, 1] - src[g, 1]).mean() for g in groups.values()])
    order = np.argsort(ys)
    ys, res = ys[order], res[order]

    def to_px(p: np.ndarray) -> np.ndarray:
        q = np.array([p[0], -p[1]])
        q[1] += float(np.interp(q[1], ys, res))
        return s * r @ q + t

    return to_px, s


# ------------------------------------------------------------------ frontal points
def frontal_points(model, image: np.ndarray, mesh: FaceMesh
                   ) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, np.ndarray]]:
    """Every frontal reference point in photo pixels, and where each came from.

    Returns the points, their sources, and the base head's frontal projections (cm).
    """
    from .build import reference_positions

    neutral = neutral_points(model)
    _, base_proj = reference_positions(model, neutral, "right")
    base_front = base_proj["front"]
    table, unfitted = table_for(base_front)
    pts = mesh_reference_points(mesh, table)
    sources = {n: f"face mesh vertex {k}" if unfitted else
               f"face mesh around vertex {k} (fitted combination)"
               for n, k in MESH_VERTEX.items()}
    to_px, s = _base_to_front_px(base_front, pts)
    mask = silhouette(image)
    oval = mesh.points[list(FACE_OVAL), :2]
    h, w = image.shape[:2]
    for ref in points_for("front", "right"):
        name = ref.name
        if name in pts:
            continue
        predicted = to_px(base_front[name])
        got = None
        if mask is not None:
            got = _edge_from_mask(ref.rule, mask, predicted, pts, s)
            if got is not None:
                sources[name] = "silhouette"
        if got is None and name.startswith("face_edge"):
            got = _edge_from_oval(name, oval, predicted)
            if got is not None:
                sources[name] = "face-mesh outline"
        if got is None:
            got = predicted
            sources[name] = "base head laid on the face"
        pts[name] = np.clip(got, [0.0, 0.0], [float(w), float(h)])
    return pts, sources, base_front


def _edge_from_mask(rule: dict, mask: np.ndarray, predicted: np.ndarray,
                    pts: dict[str, np.ndarray], px_per_cm: float) -> np.ndarray | None:
    """An outline point from the silhouette, by its reference rule's direction.

    ``+y`` (the top of the head): the silhouette's top row, at its middle. ``+x`` /
    ``-x`` (the image's right / left: the speaker's left / right): the point of the
    silhouette's edge on that side (within 1 cm of height) nearest to where the base
    head predicts it (``predicted``, laid onto the feature points found; see
    :func:`_base_to_front_px`). The rule's own band extreme is not searched in the
    image: where the outline runs nearly vertical, which of its rows holds the extreme
    is ill-defined (on the MakeHuman head it missed the true point by 8-12 px along the
    outline), and across the outline the silhouette is sharp. Accepted only within 2 cm
    of the prediction.
    """
    ext = rule.get("extreme", "")
    rows = np.flatnonzero(mask.any(axis=1))
    if len(rows) == 0:
        return None
    cx = float(pts["nose_root"][0])
    if ext == "+y":
        top = int(rows[0])
        cols = np.flatnonzero(mask[top])
        got = np.array([float(cols.mean()) + 0.5, float(top)])
    elif ext in ("+x", "-x"):
        half = px_per_cm  # the edge within 1 cm of height, every half pixel
        edge = []
        for y in np.arange(predicted[1] - half, predicted[1] + half + 0.5, 0.5):
            e = _row_extent(mask, float(y), cx)
            if e is not None:
                edge.append((e[1] if ext == "+x" else e[0], float(y)))
        if not edge:
            return None
        ea = np.array(edge)
        got = ea[int(np.argmin(np.hypot(*(ea - predicted).T)))]
    else:
        return None
    return got if np.hypot(*(got - predicted)) <= 2.0 * px_per_cm else None


def _edge_from_oval(name: str, oval: np.ndarray, predicted: np.ndarray) -> np.ndarray | None:
    """The face-mesh outline at the predicted height, on the named side."""
    y = float(predicted[1])
    cx = float(oval[:, 0].mean())
    best = None
    n = len(oval)
    for i in range(n):
        a, b = oval[i], oval[(i + 1) % n]
        if (a[1] - y) * (b[1] - y) > 0 or a[1] == b[1]:
            continue
        t = (y - a[1]) / (b[1] - a[1])
        x = a[0] + t * (b[0] - a[0])
        if (x > cx) == name.endswith("_left") and (best is None
                                                   or abs(x - cx) > abs(best - cx)):
            best = x
    return None if best is None else np.array([best, y])


# ------------------------------------------------------------------ expression
#: Outer and inner lip midpoints of the mesh (upper outer, upper inner, lower inner,
#: lower outer).
LIP_MIDLINE = (0, 13, 14, 17)
#: Below this much red lip (upper plus lower, px) the lips' texture cannot be taken.
MIN_LIP_PX = 3.0


def lip_height_px(mesh: FaceMesh) -> float:
    """How much red lip the photo shows on the midline: upper plus lower lip height, px."""
    uo, ui, li, lo = (mesh.points[k, :2] for k in LIP_MIDLINE)
    return float(np.hypot(*(ui - uo)) + np.hypot(*(lo - li)))


def _mouth_measures(front_cm: dict[str, np.ndarray]) -> tuple[float, float, float]:
    """(gap, width, corner lift) in cm from upper/lower inner lips and the corners."""
    ui, li = front_cm["lip_upper_inner_mid"], front_cm["lip_lower_inner_mid"]
    cl, cr = front_cm["lip_corner_left"], front_cm["lip_corner_right"]
    gap = float(ui[1] - li[1])
    width = float(cl[0] - cr[0])
    lift = float((cl[1] + cr[1]) / 2 - (ui[1] + li[1]) / 2)
    return gap, width, lift


def _base_mouth(model, alpha: np.ndarray) -> dict[str, np.ndarray]:
    p = model.points(alpha)
    return {n: project(p[model.landmark(n)], "front") for n in MOUTH_POINTS}


def _eye_width(front: dict[str, np.ndarray]) -> float:
    return float(front["eye_outer_left"][0] - front["eye_outer_right"][0])


def mouth_state(model, person_cm: dict[str, np.ndarray]) -> MouthState:
    """Open mouth and smile, measured against the base head at rest (see the module doc).

    ``person_cm``: frontal cm (x, y) of the four :data:`MOUTH_POINTS` and the outer eye
    corners, origin at the nose root.
    """
    base = _base_mouth(model, rest_alpha(model))
    base_eyes = model.points(rest_alpha(model))
    be = {n: project(base_eyes[model.landmark(m)], "front")
          for n, m in (("eye_outer_left", "eye_left_outer"),
                       ("eye_outer_right", "eye_right_outer"))}
    k = _eye_width(person_cm) / _eye_width(be)
    g0, w0, l0 = _mouth_measures(base)
    g, w, lift = _mouth_measures(person_cm)
    ratio = w / (k * w0)
    dlift = lift - k * l0
    return MouthState(gap_cm=g - k * g0, width_ratio=ratio, lift_cm=dlift,
                      open=(g - k * g0) > OPEN_GAP_CM,
                      smiling=ratio > SMILE_WIDTH or dlift > SMILE_LIFT_CM)


def fit_expression(model, person_cm: dict[str, np.ndarray], state: MouthState,
                   ridge: float = 0.05) -> np.ndarray:
    """The base model's parameters (6,) whose mouth shows the photo's expression.

    Linear least squares (the model is linear) of :data:`EXPRESSION_PARAMS` around the
    rest position on the three mouth measures' departures from rest (:func:`mouth_state`),
    with a small ridge so that unmeasured directions stay at rest.
    """
    rest = rest_alpha(model)
    if state.neutral:
        return rest.copy()
    idx = [model.PARAMS.index(n) for n in EXPRESSION_PARAMS]
    m0 = np.array(_mouth_measures(_base_mouth(model, rest)))
    jac = np.zeros((3, len(idx)))
    for j, i in enumerate(idx):
        a = rest.copy()
        a[i] += 1.0
        jac[:, j] = np.array(_mouth_measures(_base_mouth(model, a))) - m0
    w0 = m0[1]
    target = np.array([state.gap_cm if state.open else 0.0,
                       (state.width_ratio - 1.0) * w0 if state.smiling else 0.0,
                       state.lift_cm if state.smiling else 0.0])
    a_mat = np.vstack([jac, math.sqrt(ridge) * np.eye(len(idx))])
    b_vec = np.concatenate([target, np.zeros(len(idx))])
    delta = np.linalg.lstsq(a_mat, b_vec, rcond=None)[0]
    out = rest.copy()
    out[idx] += delta
    lo, hi = model.viseme_alpha.min(axis=0), model.viseme_alpha.max(axis=0)
    return np.clip(out, lo, hi)


def expression_offsets(model, alpha: np.ndarray, anchors) -> dict[str, np.ndarray]:
    """Frontal displacement (cm) of each model-point reference point from rest to ``alpha``."""
    rest = model.points(rest_alpha(model))
    posed = model.points(alpha)
    return {n: project(posed[a.index] - rest[a.index], "front")
            for n, a in anchors.items() if a.kind == "point"}


# ------------------------------------------------------------------ profile
def _person_heights(base_proj: dict[str, dict[str, np.ndarray]],
                    front_cm: dict[str, np.ndarray]):
    """The person's size relative to the base head, and a map of base heights to theirs.

    ``k`` is the least-squares scale of the base's frontal points (cm, origin at the
    nose root) onto the person's; ``height(y)`` maps a base height (cm) to the person's:
    ``k y`` plus the residual of the points both views share, interpolated piecewise
    linearly in the base's heights (held constant above the highest and below the
    lowest).
    """
    bf, bp = base_proj["front"], base_proj["profile"]
    common = [n for n in bf if n in front_cm and n != "nose_root"]
    a = np.array([bf[n] for n in common])
    b = np.array([front_cm[n] for n in common])
    k = float(np.sum(a * b) / np.sum(a * a))
    shared = sorted((n for n in bp if n in front_cm), key=lambda n: bp[n][1])
    by = np.array([bp[n][1] for n in shared])
    res = np.array([front_cm[n][1] - k * bp[n][1] for n in shared])

    def height(y: float) -> float:
        return k * y + float(np.interp(y, by, res))

    return k, height


def profile_from_base(model, front_cm: dict[str, np.ndarray], cm_per_px: float,
                      ) -> tuple[ViewLandmarks, float]:
    """Profile points (a right profile) from the base head, scaled to the person.

    Depth (z) is the base head's times ``k``, the person's size relative to the base
    (least squares over the frontal points); heights (y) follow the person's frontal
    points (piecewise linear in the base's heights between the points both views share).
    Laid out in a blank image at the frontal photo's scale. Returns the view and ``k``.
    """
    from .build import reference_positions

    neutral = neutral_points(model)
    _, base_proj = reference_positions(model, neutral, "right")
    bp = base_proj["profile"]
    k, height = _person_heights(base_proj, front_cm)
    cm = {n: np.array([k * p[0], height(p[1])]) for n, p in bp.items()}
    cm["nose_root"] = np.zeros(2)
    zs = np.array([c[0] for c in cm.values()])
    ys = np.array([c[1] for c in cm.values()])
    pad = 40.0
    ox = pad - zs.min() / cm_per_px
    oy = pad + ys.max() / cm_per_px
    width = math.ceil(ox + zs.max() / cm_per_px + pad)
    height_px = math.ceil(oy - ys.min() / cm_per_px + pad)
    pts = {n: (float(ox + c[0] / cm_per_px), float(oy - c[1] / cm_per_px))
           for n, c in cm.items()}
    return ViewLandmarks((width, height_px), pts, image=None), k


# ------------------------------------------------------------------ the whole
def _to_cm(points: dict[str, np.ndarray], cm_per_px: float) -> dict[str, np.ndarray]:
    ox, oy = points["nose_root"]
    return {n: np.array([(x - ox) * cm_per_px, -(y - oy) * cm_per_px])
            for n, (x, y) in points.items()}


def _frontal_scale(pts: dict[str, np.ndarray], base_front: dict[str, np.ndarray],
                   known_distance: KnownDistance | None) -> float:
    """The frontal photo's scale in cm per px, as :func:`to_model_units` finds it."""
    from .landmarks import _scale_to

    ox, oy = pts["nose_root"]
    q = {n: np.array([x - ox, -(y - oy)]) for n, (x, y) in pts.items()}
    if known_distance is not None:
        return known_distance.cm / float(np.hypot(*(pts[known_distance.start]
                                                    - pts[known_distance.end])))
    return _scale_to(q, base_front, None)


def _take_off_expression(model, pts: dict[str, np.ndarray], alpha: np.ndarray,
                         cm_per_px: float, size: tuple[int, int]) -> list[str]:
    """Move the mouth's points in ``pts`` (px) back by the base model's motion to ``alpha``.

    Returns
    -------
    list of str
        The names of the points moved.
    """
    from .build import reference_positions

    w, h = size
    anchors, _ = reference_positions(model, neutral_points(model), "right")
    off = expression_offsets(model, alpha, anchors)
    moved = []
    for n in NEUTRALIZED:
        if n in off and n in pts:
            d = off[n] / cm_per_px
            pts[n] = np.clip(pts[n] - np.array([d[0], -d[1]]), 0, [w, h])
            moved.append(n)
    return moved


def _neutralized_note(state, what: str, moved: list[str], mesh: FaceMesh) -> str:
    """The note that says the mouth was posed and its motion taken off (and the lips' risk)."""
    red = lip_height_px(mesh)
    lips = ("the lip texture is taken from the photo's lips through that pose"
            if red >= MIN_LIP_PX else
            f"the photo shows too little of the lips ({red:.1f} px of red lip above "
            "and below the mouth) to take their texture from: the lips may show skin "
            "or teeth colours")
    return (f"the mouth is {what} (inner-lip gap {state.gap_cm * 10:.1f} mm, "
            f"width {state.width_ratio:.2f} x rest, corners "
            f"{state.lift_cm * 10:+.1f} mm): the base model was posed to it and "
            f"its motion taken off {len(moved)} mouth points, so the head is "
            f"built at rest; {lips}")


def auto_landmarks(model, front_photo: np.ndarray, profile_photo: np.ndarray | None = None,
                   *, known_distance: KnownDistance | None = None,
                   neutralize: bool = True, source: str | None = None,
                   profile_source: str | None = None) -> AutoLandmarks:
    """Find the reference points of a frontal photo (and a profile photo) automatically.

    Parameters
    ----------
    model
        The base :class:`~festvis.model.ArticulatoryModel`.
    front_photo
        (H, W, 3) uint8, a frontal portrait.
    profile_photo
        (H, W, 3) uint8, a right profile on a plain background, or None.
    known_distance
        An optional frontal scale (e.g. a measured outer eye-corner distance).
    neutralize
        Take a smile or an open mouth off the mouth's points (see :func:`neutralize`).
    source, profile_source
        The photos' file names, for messages.

    Raises
    ------
    MissingExtraError
        Without the ``festvis[auto]`` extra.
    NoFaceError, InputError
        No face in the photo; a profile photo on a busy background.
    """
    img = np.asarray(front_photo)
    mesh = find_face_mesh(img, source=source)
    pts, sources, base_front = frontal_points(model, img, mesh)
    h, w = img.shape[:2]
    notes: list[str] = [n for n in (table_for(base_front)[1],) if n]
    cm_per_px = _frontal_scale(pts, base_front, known_distance)
    front_cm = _to_cm(pts, cm_per_px)
    extra = {"lip_upper_inner_mid": mesh.points[INNER_LIPS[0], :2],
             "lip_lower_inner_mid": mesh.points[INNER_LIPS[1], :2]}
    extra_cm = _to_cm({**extra, "nose_root": pts["nose_root"]}, cm_per_px)
    measures = {**front_cm, **{k: v for k, v in extra_cm.items() if k != "nose_root"}}
    state = mouth_state(model, measures)
    alpha = fit_expression(model, measures, state) if neutralize else rest_alpha(model)
    if not state.neutral:
        what = " and ".join(s for s, on in (("open", state.open), ("smiling", state.smiling))
                            if on)
        if neutralize:
            moved = _take_off_expression(model, pts, alpha, cm_per_px, (w, h))
            front_cm = _to_cm(pts, cm_per_px)
            notes.append(_neutralized_note(state, what, moved, mesh))
        else:
            notes.append(f"the mouth is {what}; not neutralized (--no-neutralize)")
    front_view = ViewLandmarks((int(w), int(h)), {n: (float(x), float(y))
                                                  for n, (x, y) in pts.items()},
                               image=source)
    if profile_photo is None:
        prof_view, k = profile_from_base(model, front_cm, cm_per_px)
        blank = np.zeros((prof_view.size[1], prof_view.size[0], 3), dtype=np.uint8)
        notes.append(f"no profile photo: the depth comes from the base head, scaled to the "
                     f"person (x {k:.3f}); heights follow the frontal photo")
        for n in prof_view.points:
            sources.setdefault("profile:" + n, "base head")
        lm = Landmarks(front_view, prof_view, "right", known_distance, source)
        return AutoLandmarks(lm, mesh, state, alpha, blank, False, sources, notes)
    prof = np.asarray(profile_photo)
    prof_view = profile_from_silhouette(model, prof, front_cm, cm_per_px,
                                        source=profile_source)
    for n in prof_view.points:
        sources["profile:" + n] = "profile silhouette"
    notes.append("profile points from the profile photo's silhouette")
    lm = Landmarks(front_view, prof_view, "right", known_distance, source)
    return AutoLandmarks(lm, mesh, state, alpha, prof, True, sources, notes)


@dataclass(frozen=True)
class _Outline:
    """A profile silhouette's outline, row by row, for finding points along it.

    Attributes
    ----------
    mask
        (H, W) bool, the foreground (the person).
    front
        (H,) the column just past each row's rightmost foreground pixel (NaN: empty row).
    back
        (H,) each row's leftmost foreground column (NaN: empty row).
    top, bottom
        The first and last foreground rows.
    source
        The photo's file name, for messages.
    """

    mask: np.ndarray
    front: np.ndarray
    back: np.ndarray
    top: int
    bottom: int
    source: str | None

    @classmethod
    def of(cls, mask: np.ndarray, source: str | None) -> _Outline:
        """The outline of a non-empty silhouette ``mask``."""
        h = mask.shape[0]
        rows = np.flatnonzero(mask.any(axis=1))
        front = np.full(h, np.nan)
        back = np.full(h, np.nan)
        for r in rows:
            cols = np.flatnonzero(mask[r])
            front[r] = cols[-1] + 1.0
            back[r] = float(cols[0])
        return cls(mask, front, back, int(rows[0]), int(rows[-1]), source)

    def pick(self, lo: float, hi: float, fn, side: np.ndarray | None = None) -> int:
        """The row in ``[lo, hi)`` (clipped to the silhouette) where ``fn`` of the outline
        (``front``, or ``side``) is reached, e.g. ``np.nanargmax`` for the most forward."""
        a = side if side is not None else self.front
        seg = np.arange(int(np.clip(lo, self.top, self.bottom)),
                        int(np.clip(hi, self.top + 1, self.bottom + 1)))
        if len(seg) == 0:
            raise InputError("cannot follow the profile photo's outline (is it a right "
                             "profile on a plain background?)", file=self.source)
        return int(seg[fn(a[seg])])


def _front_outline_points(o: _Outline, tip_r: int, ppc: float) -> dict[str, tuple[float, float]]:
    """The points of the face's front outline, (x, y) in px, at the scale ``ppc`` (px/cm).

    Each is searched for in a height band below the previous one, in cm of the person's
    face; the chin is where the outline leaves the lower lip's 2.5 cm depth band.
    """
    front = o.front
    root = o.pick(tip_r - 4.0 * ppc, tip_r - 0.5 * ppc, np.nanargmin)
    sub = o.pick(tip_r + 0.3 * ppc, tip_r + 2.0 * ppc, np.nanargmin)
    up = o.pick(sub + 1, sub + 1.5 * ppc, np.nanargmax)
    lo = o.pick(up + 0.6 * ppc, up + 2.5 * ppc, np.nanargmax)
    pog = o.pick(lo + 0.5 * ppc, lo + 4.0 * ppc, np.nanargmax)
    limit = front[lo] - 2.5 * ppc
    chin = pog
    while chin + 1 <= o.bottom and front[chin + 1] >= limit:
        chin += 1
    top_cols = np.flatnonzero(o.mask[o.top])
    return {"nose_root": (front[root], root + 0.5), "nose_tip": (front[tip_r], tip_r + 0.5),
            "subnasale": (front[sub], sub + 0.5), "upper_lip": (front[up], up + 0.5),
            "lower_lip": (front[lo], lo + 0.5), "chin": (front[chin], chin + 0.5),
            "head_top": (float(top_cols.mean()) + 0.5, float(o.top))}


#: The outline points whose heights fit the profile photo's scale and nose-root row:
#: the top of the head (its top row), the upper lip and the menton (the outline rules
#: above), which lie where the reference points are on the bundled head; the nose tip's
#: most forward row and the lower lip's are not (MakeHuman marks them 2-6 mm lower).
FIT_ROWS = ("head_top", "upper_lip", "chin")


def _fit_outline(o: _Outline, tip_r: int, ppc: float, front_cm: dict[str, np.ndarray]) -> tuple[
        dict[str, tuple[float, float]], float, float]:
    """Find the outline points and refit the scale on the frontal photo's heights (twice).

    Returns
    -------
    pts : dict
        The front outline's points, (x, y) in px, as the outline rules find them.
    ppc : float
        The scale, px per cm.
    oy : float
        The nose root's row, fitted from the :data:`FIT_ROWS` points.
    """
    for _ in range(2):  # refit scale and height on the frontal heights, find the points again
        pts = _front_outline_points(o, tip_r, ppc)
        names = [n for n in FIT_ROWS if n in front_cm]
        rows_px = np.array([pts[n][1] for n in names])
        ycm = np.array([front_cm[n][1] for n in names])
        # rows = oy - ppc * y_cm
        (oy_fit, neg_ppc), *_ = np.linalg.lstsq(np.stack([np.ones_like(ycm), ycm], 1),
                                                rows_px, rcond=None)
        ppc = float(-neg_ppc)
    return pts, ppc, float(oy_fit)


def _band(centre: float, half_cm: float, ppc: float) -> tuple[float, float]:
    """The rows within ``half_cm`` cm of ``centre`` at ``ppc`` px per cm."""
    return centre - half_cm * ppc, centre + half_cm * ppc


def profile_from_silhouette(model, photo: np.ndarray, front_cm: dict[str, np.ndarray],
                            cm_per_px: float, source: str | None = None) -> ViewLandmarks:
    """Right-profile reference points from the silhouette of a photo on a plain background.

    The face's front outline (the rightmost foreground pixel of each row) gives the
    nose tip's depth (its most forward point), the upper lip (the most forward point
    below the deepest one under the nose) and the chin (where the outline leaves the
    lower lip's 2.5 cm depth band below it: the reference rule's menton); the top of
    the head is the silhouette's top row. The scale (px per cm) and the nose root's row
    are the least-squares fit of the :data:`FIT_ROWS` points' rows to their heights in
    the frontal photo. The other points both photos show (nose root, nose tip, lower
    lip) lie on the outline at their frontal heights. The subnasale, the throat, the
    back of the head and the neck lie on the outline at the heights the base head gives
    them (mapped through the points both photos show). The eye and lip corners, which
    the outline does not show, take their heights from the frontal photo and their
    depth behind the nose root from the base head, scaled by the head's length (nose
    tip to the back of the head) relative to the base's; so does the head top's depth.

    Raises
    ------
    InputError
        If the background is not plain (mark the profile with ``festvis annotate``).
    """
    from .build import reference_positions

    mask = silhouette(photo)
    if mask is None:
        raise InputError("the profile photo's background is not plain, so its outline "
                         "cannot be found: place the profile points with festvis annotate "
                         "FRONT PROFILE --auto -o LANDMARKS.json, then individualize with "
                         "--landmarks", file=source)
    h, w = mask.shape
    o = _Outline.of(mask, source)
    neutral = neutral_points(model)
    _, base_proj = reference_positions(model, neutral, "right")
    bp = base_proj["profile"]
    top, bottom = o.top, o.bottom
    upper = np.arange(top, top + int(0.75 * (bottom - top)))
    tip_r = int(upper[np.nanargmax(o.front[upper])])
    # a first scale from the base head's height of the nose tip below the head top
    ppc = (tip_r - top) / (bp["head_top"][1] - bp["nose_tip"][1])
    found, ppc, oy = _fit_outline(o, tip_r, ppc, front_cm)

    def row(name: str) -> float:
        return float(np.clip(oy - front_cm[name][1] * ppc, top, bottom))

    def on_front(y: float) -> tuple[float, float]:
        return float(o.front[int(np.clip(y, top, bottom))]), y

    pts = {n: found[n] for n in ("head_top", "upper_lip", "chin")}
    pts["nose_root"] = on_front(row("nose_root"))
    pts["nose_tip"] = (found["nose_tip"][0], row("nose_tip"))
    pts["lower_lip"] = on_front(row("lower_lip"))
    ox = pts["nose_root"][0]
    _, height = _person_heights(base_proj, front_cm)
    for n, side in (("subnasale", o.front), ("throat", o.front), ("head_back", o.back),
                    ("nape", o.back)):
        r = int(np.clip(oy - height(bp[n][1]) * ppc, top, bottom))
        if not np.isfinite(side[r]):
            raise InputError("cannot follow the profile photo's outline (is it a right "
                             "profile on a plain background?)", file=source)
        pts[n] = (float(side[r]), r + 0.5)
    # the corners: heights from the front photo, depth from the base head, scaled by the
    # head's length (nose tip to the back of the head) relative to the base's
    kd = (pts["nose_tip"][0] - pts["head_back"][0]) / ppc / (bp["nose_tip"][0]
                                                             - bp["head_back"][0])
    for n in ("eye_outer_right", "lip_corner_right"):
        pts[n] = (ox + kd * bp[n][0] * ppc, oy - front_cm[n][1] * ppc)
    pts["head_top"] = (ox + kd * bp["head_top"][0] * ppc, pts["head_top"][1])
    out = {n: (float(np.clip(x, 0, w)), float(np.clip(y, 0, h))) for n, (x, y) in pts.items()
           if n in bp}
    return ViewLandmarks((int(w), int(h)), out, image=source)


# ------------------------------------------------------------------ texture
#: Mesh vertices on the cheeks, where the skin colour is measured.
CHEEKS = (50, 280, 205, 425)


def skin_colour(photo: np.ndarray, mesh: FaceMesh) -> np.ndarray:
    """(3,) median RGB of the cheeks (discs of 4% of the face's width around them)."""
    img = np.asarray(photo, dtype=float)[:, :, :3]
    h, w = img.shape[:2]
    oval = mesh.points[list(FACE_OVAL), :2]
    r = max(2.0, 0.04 * float(np.ptp(oval[:, 0])))
    yy, xx = np.mgrid[0:h, 0:w]
    sel = np.zeros((h, w), dtype=bool)
    for k in CHEEKS:
        cx, cy = mesh.points[k, :2]
        sel |= (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 <= r * r
    return np.median(img[sel], axis=0)


def face_area_photo(photo: np.ndarray, mesh: FaceMesh) -> tuple[np.ndarray, np.ndarray]:
    """The frontal photo with everything outside the face blended into the skin colour.

    Outside the face mesh's outline (hair, ears, background, clothes) a frontal texture
    would stretch whatever lies there over the sides and the top of the head. Instead
    the photo fades, over a band of 6% of the face's width just inside the outline, into
    the cheeks' colour (:func:`skin_colour`). Returns the image (H, W, 3) uint8 and the
    weight (H, W) of the photo in it, 0..1.
    """
    from PIL import Image, ImageDraw
    from scipy import ndimage

    img = np.asarray(photo, dtype=float)[:, :, :3]
    h, w = img.shape[:2]
    oval = mesh.points[list(FACE_OVAL), :2]
    width = float(np.ptp(oval[:, 0]))
    mask = Image.new("L", (w, h), 0)
    ImageDraw.Draw(mask).polygon([(float(x), float(y)) for x, y in oval], fill=255)
    inside = np.asarray(mask) > 0
    # distance inside the outline, px -> weight rising from 0 at the outline to 1
    depth = ndimage.distance_transform_edt(inside)
    band = max(2.0, 0.06 * width)
    weight = smoothstep(depth / band)
    skin = skin_colour(img, mesh)
    out = weight[:, :, None] * img + (1.0 - weight[:, :, None]) * skin
    return np.clip(np.rint(out), 0, 255).astype(np.uint8), weight


def tinted_texture(model, skin: np.ndarray) -> np.ndarray:
    """The base texture recoloured to the person's skin (per-channel gain at the cheeks).

    What the photo cannot show (the back of the head in frontal mode) keeps the base
    texture; tinted, it matches the face instead of showing the base head's own colour.
    """
    tex = np.asarray(model.texture, dtype=float)[:, :, :3]
    h, w = tex.shape[:2]
    neutral = neutral_points(model)
    verts = model.render_from_points(neutral)
    samples = []
    for name in ("cheek_left", "cheek_right"):
        if name not in model.landmarks:
            continue
        p = neutral[model.landmarks[name]]
        k = int(np.argmin(np.linalg.norm(verts - p, axis=1)))
        u, v = model.uv[k]
        c, r = int(np.clip(u * w, 0, w - 1)), int(np.clip((1 - v) * h, 0, h - 1))
        samples.append(tex[max(0, r - 4):r + 5, max(0, c - 4):c + 5].reshape(-1, 3))
    base = np.median(np.concatenate(samples), axis=0) if samples else np.median(
        tex.reshape(-1, 3), axis=0)
    gain = np.asarray(skin, dtype=float) / np.maximum(base, 1.0)
    return np.clip(np.rint(tex * gain), 0, 255).astype(np.uint8)


def individualize_auto(model, front_photo: np.ndarray, profile_photo: np.ndarray | None = None,
                       options=None, *, known_distance: KnownDistance | None = None,
                       neutralize: bool = True, source: str | None = None,
                       profile_source: str | None = None):
    """Individualize ``model`` from photos with automatic landmarks.

    Returns ``(Individualized, AutoLandmarks)``; the notes of the latter are also in the
    model's report (``auto_notes``). ``options`` is a
    :class:`~festvis.individualize.build.Options`; without a profile photo the texture
    is frontal.
    """
    import dataclasses

    from .build import Options, individualize

    found = auto_landmarks(model, front_photo, profile_photo, known_distance=known_distance,
                           neutralize=neutralize, source=source,
                           profile_source=profile_source)
    opts = options or Options()
    if not found.has_profile and opts.texture != "frontal":
        found.notes.append("no profile photo: the texture is frontal")
        opts = dataclasses.replace(opts, texture="frontal")
    if not found.mouth.neutral and neutralize:
        opts = dataclasses.replace(opts, texture_alpha=tuple(float(a) for a in
                                                             found.photo_alpha))
    photo, _ = face_area_photo(front_photo, found.mesh)
    skin = skin_colour(front_photo, found.mesh)
    base = dataclasses.replace(model, texture=tinted_texture(model, skin))
    found.notes.append("outside the face's outline the texture fades into the cheeks' "
                       "colour; the back of the head takes the base texture in that colour")
    result = individualize(base, found.landmarks, photo, found.profile_photo, opts)
    result.report["auto_notes"] = list(found.notes)
    result.report["auto_sources"] = dict(found.sources)
    result.model.metadata["individualized"]["auto_notes"] = list(found.notes)
    return result, found
