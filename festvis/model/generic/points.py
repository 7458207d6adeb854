"""The 283 model points of the generic head, on its neutral surface.

Like the paper's head (section 2.1): flesh points (beads) on the jaw line, chin, cheeks, nose,
forehead and around the lips; 30 points on the lip contours (16 on the outer contour including
the two commissures, 14 on the inner contour, which shares the commissures); 8 points around
the eyes; one upper and one lower incisor point; points on the front of the neck for the larynx.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .surface import MOUTH_HALF_WIDTH, MOUTH_Y, front_point, jaw_border_y, lip_outer_y, surface

N_POINTS = 283
#: Relative x positions (of the half mouth width) of the 7 interior points of each lip contour.
LIP_X = np.array([-0.86, -0.6, -0.3, 0.0, 0.3, 0.6, 0.86])
#: Incisor edges in the neutral (occlusion) shape, cm.
UPPER_INCISOR = np.array([0.0, -7.45, 0.22])
LOWER_INCISOR = np.array([0.0, -7.3, 0.02])
N_NECK_ROWS, N_NECK_COLS = 5, 3


@dataclass(frozen=True)
class PointSet:
    """Named points of the neutral head.

    Attributes
    ----------
    names : tuple[str, ...]
    rest : ndarray (P, 3) cm
    side : ndarray (P,) int
        +1 above the mouth line (upper lip side), -1 below, 0 the commissures; used to keep
        the two lips apart.
    kind : tuple[str, ...]
        ``"lip"``, ``"eye"``, ``"tooth"``, ``"neck"``, ``"bead"`` per point.
    """

    names: tuple[str, ...]
    rest: np.ndarray
    side: np.ndarray
    kind: tuple[str, ...]

    def index(self, name: str) -> int:
        return self.names.index(name)


def _lip_points() -> list[tuple[str, np.ndarray, int]]:
    out: list[tuple[str, np.ndarray, int]] = []
    w = MOUTH_HALF_WIDTH
    out.append(("lip_corner_right", front_point(-w, MOUTH_Y), 0))
    out.append(("lip_corner_left", front_point(w, MOUTH_Y), 0))
    for i, t in enumerate(LIP_X):
        x = t * w
        out.append((f"lip_upper_outer_{i}", front_point(x, lip_outer_y(x, True)), 1))
    for i, t in enumerate(LIP_X):
        x = t * w
        out.append((f"lip_lower_outer_{i}", front_point(x, lip_outer_y(x, False)), -1))
    for i, t in enumerate(LIP_X):
        out.append((f"lip_upper_inner_{i}", front_point(t * w, MOUTH_Y), 1))
    for i, t in enumerate(LIP_X):
        out.append((f"lip_lower_inner_{i}", front_point(t * w, MOUTH_Y), -1))
    return out


def _eye_points() -> list[tuple[str, np.ndarray, int]]:
    out = []
    for side, s in (("right", -1.0), ("left", 1.0)):
        out.append((f"eye_{side}_inner", front_point(s * 1.75, -0.72), 1))
        out.append((f"eye_{side}_outer", front_point(s * 4.45, -0.55), 1))
        out.append((f"eye_{side}_upper", front_point(s * 3.1, -0.28), 1))
        out.append((f"eye_{side}_lower", front_point(s * 3.1, -1.12), 1))
    return out


def _perioral_points() -> list[tuple[str, np.ndarray, int]]:
    """Two rings of beads around the lips (16 each), outside the vermilion border."""
    out = []
    for ring, off in ((0, 0.45), (1, 1.05)):
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False) + np.pi / 16
        for k, t in enumerate(ang):
            cx = np.cos(t)
            x = (MOUTH_HALF_WIDTH + off * 0.9) * cx
            if np.sin(t) > 0:
                y = lip_outer_y(np.clip(x, -2.45, 2.45), True) + off * np.sin(t) * 1.15
            else:
                y = lip_outer_y(np.clip(x, -2.45, 2.45), False) + off * np.sin(t) * 1.15
            side = 1 if np.sin(t) > 0 else -1
            out.append((f"perioral_{ring}_{k:02d}", front_point(x, y), side))
    return out


def _jaw_line() -> list[tuple[str, np.ndarray, int]]:
    out = []
    for side, s in (("right", -1.0), ("left", 1.0)):
        for i, t in enumerate(np.linspace(0.1, 1.15, 10)):
            phi = s * t
            out.append((f"jawline_{side}_{i}", surface(np.array(phi), jaw_border_y(
                np.array(phi))), -1))
    out.append(("menton", front_point(0.0, -11.35), -1))
    out.append(("pogonion", front_point(0.0, -9.95), -1))
    return out


def _neck_points() -> list[tuple[str, np.ndarray, int]]:
    out = []
    for r, y in enumerate(np.linspace(-13.4, -17.6, N_NECK_ROWS)):
        for c, x in enumerate(np.linspace(-1.6, 1.6, N_NECK_COLS)):
            out.append((f"neck_{r}_{c}", front_point(x, y), -1))
    return out


def _named_beads() -> list[tuple[str, np.ndarray, int]]:
    return [
        ("nose_root", np.zeros(3), 1),
        ("nose_tip", front_point(0.0, -4.5), 1),
        ("subnasale", front_point(0.0, -5.75), 1),
        ("nose_ala_right", front_point(-1.3, -5.0), 1),
        ("nose_ala_left", front_point(1.3, -5.0), 1),
        ("glabella", front_point(0.0, 1.4), 1),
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


def _allowed(x: float, y: float) -> bool:
    ax = abs(x)
    if y < -12.4 and ax > 2.6:
        return False
    # outside the face outline (an ellipse-ish mask)
    if (x / 6.7) ** 2 + ((y + 3.5) / 9.3) ** 2 > 1.0:
        return False
    # not on the lips (the contour points cover them) nor in the eyes
    if ((x / (MOUTH_HALF_WIDTH + 0.3)) ** 2 + ((y - MOUTH_Y) / 1.0) ** 2) < 1.0:
        return False
    return not (((ax - 3.1) / 1.6) ** 2 + ((y + 0.7) / 0.62) ** 2) < 1.0


def make_points(seed: int = 283) -> PointSet:
    """Place the 283 points of the generic head on its neutral surface (deterministic)."""
    items: list[tuple[str, np.ndarray, int]] = []
    kinds: list[str] = []
    for group, kind in ((_lip_points(), "lip"), (_eye_points(), "eye"),
                        ([("upper_incisor", UPPER_INCISOR, 1),
                          ("lower_incisor", LOWER_INCISOR, -1)], "tooth"),
                        (_neck_points(), "neck"), (_named_beads(), "bead"),
                        (_jaw_line(), "bead"), (_perioral_points(), "bead")):
        items += group
        kinds += [kind] * len(group)
    placed = np.array([p for _, p, _ in items])
    need = N_POINTS - len(items)
    min_d = 0.76
    chosen: list[np.ndarray] = []
    for x, y in _fill_candidates(seed):
        if len(chosen) == need:
            break
        if not _allowed(x, y):
            continue
        p = front_point(x, y)
        existing = np.vstack([placed, np.array(chosen)]) if chosen else placed
        if np.min(np.linalg.norm(existing - p, axis=1)) < min_d:
            continue
        chosen.append(p)
    if len(chosen) != need:
        raise RuntimeError(f"could place only {len(chosen)} of {need} fill beads")
    for k, p in enumerate(chosen):
        items.append((f"bead_{k:03d}", p, 1 if p[1] > MOUTH_Y else -1))
        kinds.append("bead")
    names = tuple(n for n, _, _ in items)
    rest = np.array([p for _, p, _ in items], dtype=np.float64)
    side = np.array([s for _, _, s in items], dtype=np.int64)
    return PointSet(names=names, rest=rest, side=side, kind=tuple(kinds))
