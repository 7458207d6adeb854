"""The 283 model points of the generic head: vertices of the MakeHuman head where the paper puts
its beads.

Like the paper's head (section 2.1): flesh points (beads) on the jaw line, chin, cheeks, nose,
forehead and around the lips; 30 points on the lip contours (16 on the outer contour including
the two commissures, 14 on the inner contour, the lip contact line, which shares the
commissures); 8 points around the eyes; one upper and one lower incisor point (on MakeHuman's
teeth); points on the front of the neck for the larynx. Every point is a vertex of the head
(``PointSet.vertex``), so the generator moves points and render mesh alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from .anatomy import Anatomy, anatomy
from .makehuman import HeadSource, load_source

N_POINTS = 283
#: Relative x positions (of the half mouth width) of the 7 interior points of each lip contour.
LIP_X = np.array([-0.86, -0.6, -0.3, 0.0, 0.3, 0.6, 0.86])
#: Height (cm) of the vermilion border above / below the mouth line at the midline.
UPPER_VERMILION = 0.75
LOWER_VERMILION = 0.9
#: Heights (cm) of the rows of neck points (MakeHuman's rows of neck vertices, from under
#: the chin down past the larynx) and their number of columns.
NECK_ROWS = (-12.6, -13.9, -15.4)
N_NECK_COLS = 3


@dataclass(frozen=True)
class PointSet:
    """Named points of the neutral head.

    Attributes
    ----------
    names : tuple[str, ...]
    vertex : ndarray (P,) int, the head vertex each point is.
    rest : ndarray (P, 3) cm
    side : ndarray (P,) int
        +1 above the mouth line (upper lip side), -1 below, 0 the commissures.
    kind : tuple[str, ...]
        ``"lip"``, ``"eye"``, ``"tooth"``, ``"neck"``, ``"bead"`` per point.
    """

    names: tuple[str, ...]
    vertex: np.ndarray
    rest: np.ndarray
    side: np.ndarray
    kind: tuple[str, ...]

    def index(self, name: str) -> int:
        return self.names.index(name)


def vertex_normals(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (V, 3)."""
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


class _Placer:
    def __init__(self, src: HeadSource, anat: Anatomy) -> None:
        self.v = src.vertices
        self.anat = anat
        n = vertex_normals(src.vertices, src.faces)
        self.outer = src.part_mask("skin") & ~anat.cavity
        # the face: facing forwards and in front of the ears (the beads are on the face)
        self.front = np.where(self.outer & (n[:, 2] > 0.25) & (src.vertices[:, 2] > -5.0))[0]
        self.taken: set[int] = set()

    def take(self, k: int) -> int:
        self.taken.add(int(k))
        return int(k)

    def free(self, cand: np.ndarray) -> np.ndarray:
        return cand[[int(c) not in self.taken for c in cand]]

    def front_vertex(self, x: float, y: float, side: int | None = None) -> int:
        """The outer-face vertex nearest to frontal position (x, y) (of a lip side if given)."""
        cand = self.free(self.front)
        if side is not None:
            cand = cand[self.anat.side[cand] == side]
        d = np.hypot(self.v[cand, 0] - x, self.v[cand, 1] - y)
        return self.take(cand[np.argmin(d)])


def _lip_points(pl: _Placer) -> list[tuple[str, int, int]]:
    a = pl.anat
    v = pl.v
    w = a.mouth_half_width
    path = np.concatenate([a.contact_right, a.contact_left])
    upper = path[a.side[path] == 1]
    lower = path[a.side[path] == -1]
    cr, cl = a.commissures
    out = [("lip_corner_right", pl.take(cr), 0), ("lip_corner_left", pl.take(cl), 0)]
    for i, t in enumerate(LIP_X):
        x = t * w
        tt = min(abs(t), 1.0)
        out.append((f"lip_upper_outer_{i}", pl.front_vertex(
            x, a.mouth_y + UPPER_VERMILION * (1 - tt**2) ** 0.7, 1), 1))
    for i, t in enumerate(LIP_X):
        x = t * w
        tt = min(abs(t), 1.0)
        out.append((f"lip_lower_outer_{i}", pl.front_vertex(
            x, a.mouth_y - LOWER_VERMILION * (1 - tt**2) ** 0.8, -1), -1))
    for i, t in enumerate(LIP_X):
        out.append((f"lip_upper_inner_{i}",
                    pl.take(upper[np.argmin(np.abs(v[upper, 0] - t * w))]), 1))
    for i, t in enumerate(LIP_X):
        out.append((f"lip_lower_inner_{i}",
                    pl.take(lower[np.argmin(np.abs(v[lower, 0] - t * w))]), -1))
    return out


def _eye_points(pl: _Placer) -> list[tuple[str, int, int]]:
    out = []
    for side, s in (("right", -1.0), ("left", 1.0)):
        out.append((f"eye_{side}_inner", pl.front_vertex(s * 1.85, -0.45), 1))
        out.append((f"eye_{side}_outer", pl.front_vertex(s * 4.3, -0.3), 1))
        out.append((f"eye_{side}_upper", pl.front_vertex(s * 3.1, 0.15), 1))
        out.append((f"eye_{side}_lower", pl.front_vertex(s * 3.1, -0.95), 1))
    return out


def _teeth_points(src: HeadSource) -> list[tuple[str, int, int]]:
    v = src.vertices
    out = []
    for name, part, s in (("upper_incisor", "upper_teeth", 1), ("lower_incisor", "lower_teeth",
                                                                 -1)):
        sel = np.where(src.part_mask(part) & (np.abs(v[:, 0]) < 0.3))[0]
        # the biting edge: the lowest (upper) / highest (lower) vertex, the frontmost of ties
        edge = v[sel, 1].min() if s > 0 else v[sel, 1].max()
        tied = sel[np.abs(v[sel, 1] - edge) < 0.03]
        k = tied[np.argmax(v[tied, 2])]
        out.append((name, int(k), s))  # teeth vertices: never taken by skin points
    return out


def _perioral_points(pl: _Placer) -> list[tuple[str, int, int]]:
    """Two rings of beads around the lips (16 each), outside the vermilion border."""
    a = pl.anat
    out = []
    for ring, off in ((0, 0.45), (1, 1.05)):
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False) + np.pi / 16
        for k, t in enumerate(ang):
            x = (a.mouth_half_width + off * 0.9) * np.cos(t)
            tt = min(abs(x) / a.mouth_half_width, 1.0)
            if np.sin(t) > 0:
                y = a.mouth_y + UPPER_VERMILION * (1 - tt**2) ** 0.7 + off * np.sin(t) * 1.15
            else:
                y = a.mouth_y - LOWER_VERMILION * (1 - tt**2) ** 0.8 + off * np.sin(t) * 1.15
            side = 1 if np.sin(t) > 0 else -1
            out.append((f"perioral_{ring}_{k:02d}", pl.front_vertex(x, y, side), side))
    return out


def _jaw_line(pl: _Placer) -> list[tuple[str, int, int]]:
    """Ten points along each lower border of the jaw, from beside the chin to the angle."""
    v = pl.v
    jaw = pl.anat.jaw_weight
    out = []
    for side, s in (("right", -1.0), ("left", 1.0)):
        for i, x in enumerate(np.linspace(0.6, 5.2, 10)):
            # the lowest skin vertex there that the jaw carries (most of its rotation)
            cand = pl.free(np.where((jaw > 0.75) & (np.abs(v[:, 0] - s * x) < 0.35)
                                    & pl.outer)[0])
            out.append((f"jawline_{side}_{i}", pl.take(cand[np.argmin(v[cand, 1])]), -1))
    mid = pl.front[np.abs(v[pl.front, 0]) < 0.3]
    chin = pl.free(mid[(jaw[mid] > 0.95) & (v[mid, 1] < -9.0)])
    out.append(("menton", pl.take(chin[np.argmin(v[chin, 1])]), -1))
    band = pl.free(chin[(v[chin, 1] < -9.3) & (v[chin, 1] > -11.0)])
    out.append(("pogonion", pl.take(band[np.argmax(v[band, 2])]), -1))
    return out


def _neck_points(pl: _Placer) -> list[tuple[str, int, int]]:
    out = []
    for r, y in enumerate(NECK_ROWS):
        for c, x in enumerate(np.linspace(-1.6, 1.6, N_NECK_COLS)):
            cand = pl.free(np.where(pl.outer & (pl.v[:, 2] > -9.5))[0])
            k = cand[np.argmin(np.hypot(pl.v[cand, 0] - x, pl.v[cand, 1] - y))]
            out.append((f"neck_{r}_{c}", pl.take(k), -1))
    return out


def _named_beads(pl: _Placer) -> list[tuple[str, int, int]]:
    v = pl.v
    mid = pl.front[np.abs(v[pl.front, 0]) < 0.05]
    nose = mid[(v[mid, 1] < -2.0) & (v[mid, 1] > -6.0)]
    tip = pl.take(nose[np.argmax(v[nose, 2])])
    below = pl.free(nose[(v[nose, 1] < v[tip, 1] - 0.8) & (v[nose, 1] > -6.2)])
    sub = pl.take(below[np.argmin(v[below, 2])])
    root = pl.take(mid[np.argmin(np.linalg.norm(v[mid], axis=1))])
    return [
        ("nose_root", root, 1),
        ("nose_tip", tip, 1),
        ("subnasale", sub, 1),
        ("nose_ala_right", pl.front_vertex(-1.45, -4.9), 1),
        ("nose_ala_left", pl.front_vertex(1.45, -4.9), 1),
        ("glabella", pl.front_vertex(0.0, 1.4), 1),
    ]


def _fill_candidates(seed: int) -> np.ndarray:
    """Jittered lattice of candidate bead positions (x, y) on the face, in a fixed order."""
    rng = np.random.default_rng(seed)
    xs = np.arange(-6.6, 6.61, 0.55)
    ys = np.arange(-12.6, 5.61, 0.55)
    gx, gy = np.meshgrid(xs, ys)
    cand = np.stack([gx.ravel(), gy.ravel()], axis=1)
    cand = cand + rng.uniform(-0.15, 0.15, size=cand.shape)
    order = rng.permutation(len(cand))
    return cand[order]


def _allowed(x: float, y: float, a: Anatomy) -> bool:
    ax = abs(x)
    if y < -11.8 and ax > 2.6:
        return False
    if (x / 6.6) ** 2 + ((y + 3.5) / 9.0) ** 2 > 1.0:  # the face outline
        return False
    if ((x / (a.mouth_half_width + 0.3)) ** 2 + ((y - a.mouth_y) / 1.1) ** 2) < 1.0:
        return False  # the lips: the contour points cover them
    return not (((ax - 3.1) / 1.6) ** 2 + ((y + 0.4) / 0.62) ** 2) < 1.0  # the eyes


def make_points(seed: int = 283, src: HeadSource | None = None,
                anat: Anatomy | None = None) -> PointSet:
    """Place the 283 points of the generic head on the MakeHuman head (deterministic)."""
    src = load_source() if src is None else src
    anat = anatomy() if anat is None else anat
    pl = _Placer(src, anat)
    items: list[tuple[str, int, int]] = []
    kinds: list[str] = []
    for group, kind in ((_lip_points(pl), "lip"), (_eye_points(pl), "eye"),
                        (_teeth_points(src), "tooth"), (_neck_points(pl), "neck"),
                        (_named_beads(pl), "bead"), (_jaw_line(pl), "bead"),
                        (_perioral_points(pl), "bead")):
        items += group
        kinds += [kind] * len(group)
    used = [k for _, k, _ in items]
    if len(set(used)) != len(used):
        dup = sorted({n for n, k, _ in items if used.count(k) > 1})
        raise RuntimeError(f"points share a vertex: {dup}")
    v = src.vertices
    need = N_POINTS - len(items)
    min_d = 0.76
    chosen: list[int] = []
    taken = set(used)
    for x, y in _fill_candidates(seed):
        if len(chosen) == need:
            break
        if not _allowed(x, y, anat):
            continue
        cand = pl.free(pl.front)
        k = int(cand[np.argmin(np.hypot(v[cand, 0] - x, v[cand, 1] - y))])
        if k in taken:
            continue
        if np.min(np.linalg.norm(v[used + chosen] - v[k], axis=1)) < min_d:
            continue
        chosen.append(k)
        taken.add(k)
    if len(chosen) != need:
        raise RuntimeError(f"could place only {len(chosen)} of {need} fill beads")
    for n, k in enumerate(chosen):
        items.append((f"bead_{n:03d}", k, 1 if v[k, 1] > anat.mouth_y else -1))
        kinds.append("bead")
    vertex = np.array([k for _, k, _ in items], dtype=np.int64)
    return PointSet(names=tuple(n for n, _, _ in items), vertex=vertex,
                    rest=v[vertex].copy(), side=np.array([s for _, _, s in items],
                                                         dtype=np.int64),
                    kind=tuple(kinds))


@cache
def head_points() -> PointSet:
    """:func:`make_points` of the stored head (computed once)."""
    return make_points()
