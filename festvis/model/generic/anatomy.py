"""Anatomical landmarks of the MakeHuman head, found on its mesh and face units (deterministic).

* the jaw: the condyle axis and the jaw's skin weights, both from the ``jawOpen`` face unit —
  the lower teeth move rigidly in it, so a rotation about an x-parallel axis fitted to them
  gives the condyles; every other vertex's share of that rotation (its displacement projected
  on the rigid one) is its jaw weight: 1 on the chin, about 1.15 on the lower lip (the lip
  follows the jaw and a little more), 0 on the upper lip, fading over the cheeks and over the
  5 cm of skin under the chin, 0 on the neck (the face-unit artist's weights);
* the lips: their contact line (the edge loop where upper and lower lip meet, from the
  midline of the upper lip round the commissure to the midline of the lower lip, the shortest
  path over the front of the mouth), the commissures, the mouth line height;
* the oral cavity: MakeHuman's mouth is a bag, one closed surface with the face; the skin
  vertices that the face cannot reach without crossing the lip contact line are its inside;
* the lip side of every vertex (+1 upper, -1 lower, 0 commissure or elsewhere): by its jaw
  weight around the mouth and in the cavity.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from .makehuman import HeadSource, load_source

#: MakeHuman vertices of the upper and lower lip at the midline on the contact line.
UPPER_LIP_MID = 474
LOWER_LIP_MID = 493
#: A vertex on the outer face (the nose tip region) from which the cavity's outside is found.
FACE_SEED = 5063


@dataclass(frozen=True)
class Anatomy:
    """What the generator and the points need to know about the head (cm).

    Attributes
    ----------
    condyle : (y, z) of the jaw's rotation axis (parallel to x).
    jaw_open_deg : the rotation the ``jawOpen`` unit makes at full weight.
    jaw_weight : (V,) share of the jaw rotation each vertex follows.
    contact_right, contact_left : vertex indices of the lip contact line on each side, from the
        upper lip midline round the commissure to the lower lip midline.
    commissures : (right, left) vertex indices.
    mouth_y : height of the mouth line (mean of the midline contact points).
    mouth_half_width : half the distance between the commissures.
    cavity : (V,) bool, skin vertices inside the mouth.
    side : (V,) int lip side.
    """

    condyle: tuple[float, float]
    jaw_open_deg: float
    jaw_weight: np.ndarray
    contact_right: np.ndarray
    contact_left: np.ndarray
    commissures: tuple[int, int]
    mouth_y: float
    mouth_half_width: float
    cavity: np.ndarray
    side: np.ndarray


def rigid_jaw(rest: np.ndarray, condyle: tuple[float, float], deg: float) -> np.ndarray:
    """Displacement (V, 3) cm of points rigidly rotated by ``deg`` about the condyle axis."""
    th = np.radians(deg)
    yc, zc = condyle
    dy = rest[:, 1] - yc
    dz = rest[:, 2] - zc
    d = np.zeros_like(rest)
    d[:, 1] = dy * np.cos(th) - dz * np.sin(th) - dy
    d[:, 2] = dz * np.cos(th) + dy * np.sin(th) - dz
    return d


def _fit_jaw(src: HeadSource) -> tuple[tuple[float, float], float]:
    """Condyle (y, z) and angle (deg) of the rotation that best moves the lower teeth as jawOpen."""
    from scipy.optimize import least_squares

    sel = src.part_mask("lower_teeth")
    p, d = src.vertices[sel], src.units["jawOpen"][sel]

    def resid(q: np.ndarray) -> np.ndarray:
        return (rigid_jaw(p, (q[0], q[1]), q[2]) - d).ravel()

    q = least_squares(resid, np.array([-4.0, -8.0, 15.0]), xtol=1e-12, ftol=1e-12).x
    return (round(float(q[0]), 4), round(float(q[1]), 4)), round(float(q[2]), 4)


def _edges(faces: np.ndarray) -> np.ndarray:
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _graph(v: np.ndarray, e: np.ndarray):
    from scipy import sparse

    w = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    n = len(v)
    return sparse.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                             shape=(n, n)).tocsr()


def _contact_path(src: HeadSource, sign: float) -> np.ndarray:
    """The lip contact line on one side (sign -1 right, +1 left), upper midline to lower."""
    from scipy.sparse.csgraph import dijkstra

    v = src.vertices
    skin = src.part_mask("skin")
    e = _edges(src.faces)
    ev = v[e]
    ok = (skin[e].all(axis=1) & (sign * ev[:, :, 0].min(axis=1) >= -1e-6)
          & (ev[:, :, 2].min(axis=1) > -1.5) & (np.abs(ev[:, :, 1] + 7.2).max(axis=1) < 1.0))
    g = _graph(v, e[ok])
    idx = {int(k): i for i, k in enumerate(src.source_index)}
    a, b = idx[UPPER_LIP_MID], idx[LOWER_LIP_MID]
    _, pred = dijkstra(g, indices=a, return_predecessors=True)
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return np.array(path[::-1], dtype=np.int64)


@cache
def anatomy() -> Anatomy:
    """The anatomy of the stored MakeHuman head (computed once)."""
    return compute_anatomy(load_source())


def compute_anatomy(src: HeadSource) -> Anatomy:
    """Find the landmarks of :class:`Anatomy` on ``src``."""
    from scipy.sparse.csgraph import connected_components

    v = src.vertices
    condyle, deg = _fit_jaw(src)
    r = rigid_jaw(v, condyle, deg)
    jw = src.units["jawOpen"]
    # the share of the rigid rotation; where the rotation is tiny (near the axis) it is 0
    w = np.einsum("ij,ij->i", jw, r) / (np.einsum("ij,ij->i", r, r) + 0.05**2)
    w = np.clip(w, 0.0, 1.25)
    w[src.part_mask("lower_teeth") | src.part_mask("tongue")] = 1.0
    w[~(src.part_mask("skin") | src.part_mask("lower_teeth") | src.part_mask("tongue"))] = 0.0
    right, left = _contact_path(src, -1.0), _contact_path(src, 1.0)
    cr = int(right[np.argmin(v[right, 0])])
    cl = int(left[np.argmax(v[left, 0])])
    mouth_y = round(float(0.5 * (v[right[0], 1] + v[right[-1], 1])), 4)
    half = round(float(0.5 * (v[cl, 0] - v[cr, 0])), 4)
    # the cavity: skin not connected to the face once the contact line is removed
    skin = src.part_mask("skin")
    line = np.zeros(len(v), dtype=bool)
    line[right] = line[left] = True
    e = _edges(src.faces)
    keep = skin[e].all(axis=1) & ~line[e].any(axis=1)
    from scipy import sparse

    g = sparse.coo_matrix((np.ones(keep.sum()), (e[keep, 0], e[keep, 1])),
                          shape=(len(v), len(v)))
    _, lab = connected_components(g, directed=False)
    idx = {int(k): i for i, k in enumerate(src.source_index)}
    cavity = skin & ~line & (lab != lab[idx[FACE_SEED]])
    # lip sides: around the mouth and inside it by the jaw weight; elsewhere by height
    near = (np.abs(v[:, 0]) < half + 1.0) & (np.abs(v[:, 1] - mouth_y) < 2.0) & skin
    side = np.where(v[:, 1] >= mouth_y, 1, -1).astype(np.int64)
    side = np.where(near | cavity, np.where(w >= 0.5, -1, 1), side)
    side[[cr, cl]] = 0
    side[~skin] = 0
    return Anatomy(condyle=condyle, jaw_open_deg=deg, jaw_weight=w, contact_right=right,
                   contact_left=left, commissures=(cr, cl), mouth_y=mouth_y,
                   mouth_half_width=half, cavity=cavity, side=side)
