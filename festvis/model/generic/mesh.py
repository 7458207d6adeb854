"""The render mesh of the generic head: skin, inner lips, oral cavity, teeth.

The skin is a grid over the surface parameters (``phi``, ``y``) of
:mod:`festvis.model.generic.surface`, cut along the mouth line between the commissures so the
lips can part. From the cut, the inner lip surfaces fold back into a closed oral tube (dark),
and two arches of teeth sit behind the lips, so an open mouth reads as open. Every vertex has a
lip *side* (+1 upper, -1 lower, 0 elsewhere / commissures) that decides which model points it may
follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .points import LOWER_INCISOR, UPPER_INCISOR
from .surface import MOUTH_HALF_WIDTH, MOUTH_Y, Y_BOTTOM, Y_TOP, front_phi, surface

#: Part of the texture atlas (v range) that holds the skin; above it, teeth and mouth strips.
SKIN_V = 0.86
TEETH_UV = (0.02, 0.32, 0.885, 0.995)   # u0, u1, v0, v1
MOUTH_UV = (0.36, 0.98, 0.885, 0.995)
TONGUE_UV = (0.325, 0.355, 0.885, 0.995)
PARTS = ("skin", "inner_lip", "cavity_front", "cavity_back", "upper_teeth", "lower_teeth",
         "tongue")


@dataclass(frozen=True)
class HeadMesh:
    """The neutral render mesh.

    Attributes
    ----------
    vertices : (V, 3) cm; faces : (F, 3) int32 (counter-clockwise from the visible side);
    uv : (V, 2); side : (V,) int (+1 upper lip side, -1 lower, 0 neither/commissure);
    part : (V,) int index into :data:`PARTS`; source : (V,) int, for vertices that copy the
    binding of another vertex (inner lips, front of the cavity) that vertex, else -1.
    """

    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    side: np.ndarray
    part: np.ndarray
    source: np.ndarray


def _rows() -> np.ndarray:
    segs = [(-20.0, -13.0, 0.7), (-13.0, -11.0, 0.25), (-11.0, -8.4, 0.2),
            (-8.4, -6.0, 0.1), (-6.0, -3.5, 0.2), (-3.5, 2.0, 0.25), (2.0, 10.5, 0.5)]
    ys = [np.arange(a, b - 1e-9, s) for a, b, s in segs]
    out = np.unique(np.round(np.concatenate([*ys, np.array([10.75, 11.0, MOUTH_Y])]), 6))
    return out


def _columns(n_front: int = 26, n_side: int = 32) -> tuple[np.ndarray, float]:
    phic = float(front_phi(np.array(MOUTH_HALF_WIDTH), np.array(MOUTH_Y)))
    front = np.linspace(-phic, phic, n_front + 1)
    t = np.linspace(0.0, 1.0, n_side + 1)[1:]
    a = 0.4
    side = phic + (np.pi - phic) * (a * t + (1 - a) * t * t)
    return np.concatenate([-side[::-1], front, side]), phic


def skin_uv(phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Texture coordinates of skin surface parameters."""
    u = 0.5 + 0.5 * np.sign(phi) * (np.abs(phi) / np.pi) ** 0.8
    v = (np.asarray(y) - Y_BOTTOM) / (Y_TOP + 0.1 - Y_BOTTOM) * SKIN_V
    return np.stack([u, v], axis=-1)


def skin_params(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`skin_uv`: surface parameters (phi, y) of skin texture coordinates."""
    d = 2.0 * (np.asarray(u) - 0.5)
    phi = np.sign(d) * np.pi * np.abs(d) ** (1 / 0.8)
    y = Y_BOTTOM + np.asarray(v) / SKIN_V * (Y_TOP + 0.1 - Y_BOTTOM)
    return phi, y


class _Builder:
    def __init__(self) -> None:
        self.v: list[np.ndarray] = []
        self.uv: list[np.ndarray] = []
        self.side: list[int] = []
        self.part: list[int] = []
        self.source: list[int] = []
        self.faces: list[tuple[int, int, int]] = []

    def add(self, p: np.ndarray, uv: np.ndarray, side: int, part: str, source: int = -1) -> int:
        self.v.append(np.asarray(p, dtype=np.float64))
        self.uv.append(np.asarray(uv, dtype=np.float64))
        self.side.append(int(side))
        self.part.append(PARTS.index(part))
        self.source.append(int(source))
        return len(self.v) - 1

    def strip(self, lower: list[int], upper: list[int]) -> None:
        """Quads between two rows (lower row below upper in the surface's own orientation)."""
        for i in range(len(lower) - 1):
            a, b, c, d = lower[i], lower[i + 1], upper[i + 1], upper[i]
            if a != b:
                self.faces.append((a, b, c))
            if c != d:
                self.faces.append((a, c, d))


def build_mesh() -> HeadMesh:
    """Build the neutral render mesh of the generic head (deterministic)."""
    ys = _rows()
    phis, phic = _columns()
    jm = int(np.argmin(np.abs(ys - MOUTH_Y)))
    b = _Builder()
    grid = np.zeros((len(ys), len(phis)), dtype=np.int64)
    mouth_cols = np.where(np.abs(phis) < phic - 1e-9)[0]
    ic0, ic1 = int(mouth_cols[0]) - 1, int(mouth_cols[-1]) + 1  # commissure columns
    for j, y in enumerate(ys):
        pts = surface(phis, np.full_like(phis, y))
        uvs = skin_uv(phis, np.full_like(phis, y))
        for i in range(len(phis)):
            side = 1 if y >= MOUTH_Y else -1
            if j == jm and i in (ic0, ic1):
                side = 0  # the commissures
            grid[j, i] = b.add(pts[i], uvs[i], side, "skin")
    # lower copies of the seam vertices
    lower_seam = grid[jm].copy()
    for i in range(ic0 + 1, ic1):
        lower_seam[i] = b.add(b.v[grid[jm, i]], b.uv[grid[jm, i]], -1, "skin", -1)
    for j in range(len(ys) - 1):
        low = grid[j] if j != jm else grid[jm]
        up = grid[j + 1]
        if j + 1 == jm:
            up = lower_seam
        b.strip(list(low), list(up))
    # caps: top of the head and bottom of the neck
    top = b.add(np.array([0.0, Y_TOP + 0.05, -9.2]), skin_uv(np.array(0.0), np.array(Y_TOP)),
                0, "skin")
    b.strip(list(grid[-1]), [top] * len(phis))
    bottom = b.add(np.array([0.0, Y_BOTTOM, -7.2]), skin_uv(np.array(0.0), np.array(Y_BOTTOM)),
                   0, "skin")
    b.strip([bottom] * len(phis), list(grid[0]))
    # inner lips and oral tube, column by column between the commissures
    cols = list(range(ic0, ic1 + 1))
    seam_up = [int(grid[jm, i]) for i in cols]
    seam_lo = [int(lower_seam[i]) for i in cols]
    xs = np.array([b.v[k][0] for k in seam_up])
    central = np.sqrt(np.clip(1 - (xs / MOUTH_HALF_WIDTH) ** 2, 0, 1))
    mu0, mu1, mv0, mv1 = MOUTH_UV
    vmid = 0.5 * (mv0 + mv1)
    # (dy, dz, u) of the rows behind the seam, for the upper side (mirrored for the lower)
    rows_spec = [(0.10, -0.28, 0.0, "inner_lip"), (0.30, -0.55, 0.15, "inner_lip"),
                 (0.75, -1.1, 0.45, "cavity_front"), (1.15, -2.6, 0.75, "cavity_back")]
    prev_up, prev_lo = seam_up, seam_lo
    ring_up_last: list[int] = []
    ring_lo_last: list[int] = []
    for dy, dz, uu, part in rows_spec:
        row_up, row_lo = [], []
        for n, i in enumerate(cols):
            c = central[n]
            base = b.v[seam_up[n]]
            shrink = 1.0 if part != "cavity_back" else 0.8
            src_up = seam_up[n] if part != "cavity_back" else -1
            src_lo = seam_lo[n] if part != "cavity_back" else -1
            u = mu0 + (mu1 - mu0) * uu
            if i in (ic0, ic1):
                p = base + np.array([0.0, 0.0, dz * 0.8])
                p[0] *= shrink
                k = b.add(p, (u, vmid), 0, part, src_up)
                row_up.append(k)
                row_lo.append(k)
                continue
            pu = base + np.array([0.0, dy * (0.4 + 0.6 * c), dz])
            pl = base + np.array([0.0, -dy * (0.4 + 0.6 * c) * 1.3, dz])
            pu[0] *= shrink
            pl[0] *= shrink
            row_up.append(b.add(pu, (u, vmid + 0.03), 1, part, src_up))
            row_lo.append(b.add(pl, (u, vmid - 0.03), -1, part, src_lo))
        b.strip(row_up, prev_up)   # upper side: the surface continues downwards
        b.strip(prev_lo, row_lo)   # lower side: it continues upwards
        prev_up, prev_lo = row_up, row_lo
        ring_up_last, ring_lo_last = row_up, row_lo
    back = b.add(np.array([0.0, MOUTH_Y - 0.3, -3.6]), (mu1, vmid), 0, "cavity_back")
    b.strip([back] * len(cols), ring_up_last)
    b.strip(ring_lo_last, [back] * len(cols))
    # teeth and tongue
    for upper in (True, False):
        _teeth(b, upper)
    _tongue(b)
    return HeadMesh(
        vertices=np.array(b.v), faces=np.array(b.faces, dtype=np.int32), uv=np.array(b.uv),
        side=np.array(b.side, dtype=np.int64), part=np.array(b.part, dtype=np.int64),
        source=np.array(b.source, dtype=np.int64))


def _teeth(b: _Builder, upper: bool) -> None:
    """An arch of teeth: front face, biting edge, back face (grid rows, outside = visible)."""
    xs = np.linspace(-2.3, 2.3, 33)
    inc = UPPER_INCISOR if upper else LOWER_INCISOR
    s = 1.0 if upper else -1.0
    z_front = inc[2] - 0.3 * xs**2
    edge = inc[1] + s * 0.07 * xs**2
    # small notches between the teeth along the biting edge
    widths = np.where(np.abs(xs) < 0.9, 0.42, 0.55)
    notch = 0.05 * np.abs(np.sin(np.pi * xs / widths)) ** 4
    edge = edge + s * notch
    h = 0.95 if upper else 0.8
    thick = 0.32
    # outward normal of the arch curve z = z0 - 0.3 x^2 in the x-z plane
    nx, nz = 0.6 * xs, np.ones_like(xs)
    nrm = np.hypot(nx, nz)
    nx, nz = nx / nrm, nz / nrm
    u0, u1, v0, v1 = TEETH_UV
    us = u0 + (u1 - u0) * (xs - xs[0]) / (xs[-1] - xs[0])
    # rows in the surface's own "downward" order for the upper teeth (root front -> edge ->
    # root back); for the lower teeth the same list read upwards
    rows = [(edge + s * h, 0.0), (edge + s * 0.35 * h, 0.0), (edge, -0.05), (edge, -thick),
            (edge + s * h, -thick)]
    part = "upper_teeth" if upper else "lower_teeth"
    ids = []
    for r, (yy, inward) in enumerate(rows):
        row = []
        for n in range(len(xs)):
            # ``inward`` <= 0: that far behind the front face, along the arch's normal
            p = np.array([xs[n] + nx[n] * inward, yy[n], z_front[n] + nz[n] * inward])
            vv = v1 - (v1 - v0) * r / (len(rows) - 1)
            row.append(b.add(p, (us[n], vv), 0, part))
        ids.append(row)
    for r in range(len(ids) - 1):
        if upper:
            b.strip(ids[r + 1], ids[r])
        else:
            b.strip(ids[r], ids[r + 1])


def _tongue(b: _Builder) -> None:
    """The tongue on the floor of the mouth, behind the lower teeth (top surface, visible)."""
    ss = np.linspace(-1.0, 1.0, 17)
    ts = np.linspace(0.0, 1.0, 13)
    u0, u1, v0, v1 = TONGUE_UV
    rows = []
    for t in ts:
        row = []
        for s_ in ss:
            x = 1.85 * s_ * (0.65 + 0.35 * min(1.0, 2 * t))
            y = -8.65 + (0.72 + 0.3 * np.sin(np.pi * t)) * np.sqrt(max(0.0, 1 - s_**2))
            z = LOWER_INCISOR[2] - 0.5 - 3.4 * t
            row.append(b.add(np.array([x, y, z]), (u0 + (u1 - u0) * (s_ + 1) / 2,
                                                    v0 + (v1 - v0) * t), 0, "tongue"))
        rows.append(row)
    for i in range(len(rows) - 1):
        b.strip(rows[i], rows[i + 1])
