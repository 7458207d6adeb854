"""The colours of the generic head: a small palette texture and a texture coordinate per vertex.

MakeHuman ships no skin texture (the anny wheel has only greyscale region masks), so colours
are painted per vertex from the geometry and stored as texture coordinates into a palette
image of bands: skin (one axis towards lip red, the other towards hair), the oral mucosa
(lighter at the lips, darker deep inside), teeth (enamel to gum), tongue, and the eye (pupil,
iris, sclera by the angle from the eye's axis). The inside of the mouth darkens with the
distance from the lips (the mucosa over 4 mm, the tongue from its tip back over 1.5 cm), which
stands in for the shadow the lips and cheeks cast into it. The renderer blends the
coordinates across each triangle, so colours blend smoothly where the mesh is fine (lips,
lids). Deterministic.
"""

from __future__ import annotations

import numpy as np

from .anatomy import Anatomy
from .makehuman import HeadSource

SKIN = np.array([226, 178, 150], dtype=np.float64)
LIP = np.array([196, 122, 116], dtype=np.float64)
HAIR = np.array([58, 42, 32], dtype=np.float64)
SCLERA = np.array([236, 232, 226], dtype=np.float64)
IRIS = np.array([92, 70, 48], dtype=np.float64)
PUPIL = np.array([14, 10, 10], dtype=np.float64)
TOOTH = np.array([238, 234, 218], dtype=np.float64)
GUM = np.array([200, 110, 112], dtype=np.float64)
MUCOSA = np.array([96, 36, 44], dtype=np.float64)
DARK = np.array([26, 8, 11], dtype=np.float64)
TONGUE = np.array([112, 46, 54], dtype=np.float64)
TONGUE_BACK = np.array([36, 12, 16], dtype=np.float64)

#: Bands of the palette (v ranges, v up): skin takes half, then mucosa, teeth, tongue, eye.
BANDS = {"skin": (0.0, 0.5), "mucosa": (0.5, 0.625), "teeth": (0.625, 0.75),
         "tongue": (0.75, 0.875), "eye": (0.875, 1.0)}


def _band_v(name: str) -> float:
    a, b = BANDS[name]
    return 0.5 * (a + b)


def _smooth(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


def make_texture(size: int = 256) -> np.ndarray:
    """The palette image (size, size, 3) uint8, row 0 at the top (v = 1)."""
    v = 1.0 - (np.arange(size) + 0.5) / size
    u = (np.arange(size) + 0.5) / size
    img = np.zeros((size, size, 3))
    uu = u[None, :, None]
    for name, (a, b) in BANDS.items():
        rows = (v >= a) & (v < b)
        if name == "skin":
            h = ((v[rows] - a) / (b - a))[:, None, None]
            base = SKIN * (1 - uu) + LIP * uu
            img[rows] = base * (1 - h) + HAIR * h
        elif name == "mucosa":
            img[rows] = MUCOSA * (1 - uu) + DARK * uu
        elif name == "teeth":
            img[rows] = TOOTH * (1 - uu) + GUM * uu
        elif name == "tongue":
            img[rows] = TONGUE * (1 - uu) + TONGUE_BACK * uu
        else:
            t = uu[0, :, 0]
            c = np.where((t < 0.13)[:, None], PUPIL, np.where(
                (t < 0.3)[:, None], IRIS, SCLERA))
            img[rows] = c[None]
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def _hair(v: np.ndarray) -> np.ndarray:
    """How much hair colour a skin vertex takes: scalp above the hairline, and the brows."""
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    ax = np.abs(x)
    # hairline: high on the forehead, down over the temples to above the ears, low at the nape
    line = np.interp(z, [-16.0, -12.0, -9.5, -6.5, -3.0, 0.0],
                     [-6.5, -4.0, 1.8, 3.2, 4.6, 5.0])
    ear = (ax > 6.2) & (y < 1.5) & (z > -11.5)
    scalp = _smooth((y - line) / 0.8 + 0.5) * ~ear
    brow_y = 1.05 - 0.12 * ((ax - 2.9) / 1.6) ** 2
    brow = (np.exp(-(((y - brow_y) / 0.28) ** 2)) * _smooth((ax - 1.1) / 0.4)
            * _smooth((4.9 - ax) / 0.5) * (z > -3.0)) * 0.85
    return np.maximum(scalp, brow)


def vertex_uv(src: HeadSource, anat: Anatomy, part: np.ndarray,
              parts: tuple[str, ...]) -> np.ndarray:
    """Texture coordinates (V, 2) of every vertex into :func:`make_texture`'s palette."""
    from scipy.sparse.csgraph import dijkstra

    from .anatomy import _edges, _graph

    v = src.vertices
    uv = np.zeros((len(v), 2))
    skin = part == parts.index("skin")
    # lips: inside the vermilion border over the front of the mouth
    t = np.clip(np.abs(v[:, 0]) / anat.mouth_half_width, 0.0, 1.0)
    up = anat.mouth_y + 0.75 * (1 - t**2) ** 0.7
    lo = anat.mouth_y - 0.9 * (1 - t**2) ** 0.8
    lip = np.where(v[:, 1] >= anat.mouth_y, _smooth((up - v[:, 1]) / 0.15 + 0.5),
                   _smooth((v[:, 1] - lo) / 0.15 + 0.5))
    lip = lip * (np.abs(v[:, 0]) < anat.mouth_half_width + 0.1) * (v[:, 2] > -1.6)
    hair = _hair(v)
    b0, b1 = BANDS["skin"]
    uv[skin, 0] = 0.02 + 0.96 * lip[skin]
    uv[skin, 1] = b0 + (b1 - b0) * (0.04 + 0.92 * hair[skin])
    # the cavity: darker with the distance from the lips over its surface
    cav = part == parts.index("cavity")
    line = np.concatenate([anat.contact_right, anat.contact_left])
    e = _edges(src.faces)
    d = dijkstra(_graph(v, e[(cav | np.isin(np.arange(len(v)), line))[e].all(axis=1)]),
                 indices=line, min_only=True)
    uv[cav, 0] = 0.02 + 0.96 * _smooth(np.nan_to_num(d[cav], posinf=9.0) / 0.4)
    uv[cav, 1] = _band_v("mucosa")
    for name, s in (("upper_teeth", 1.0), ("lower_teeth", -1.0)):
        sel = part == parts.index(name)
        edge = v[sel, 1].min() if s > 0 else v[sel, 1].max()
        crown = 0.95 if s > 0 else 0.8
        uv[sel, 0] = 0.02 + 0.96 * _smooth((s * (v[sel, 1] - edge) - crown) / 0.25 + 0.5)
        uv[sel, 1] = _band_v("teeth")
    tg = part == parts.index("tongue")
    zt = v[tg, 2]
    uv[tg, 0] = 0.02 + 0.96 * _smooth((zt.max() - zt) / 1.5)
    uv[tg, 1] = _band_v("tongue")
    for name in ("eye_left", "eye_right"):
        sel = src.part_mask(name)
        c = v[sel].mean(axis=0)
        r = v[sel] - c
        ang = np.degrees(np.arccos(np.clip(r[:, 2] / np.linalg.norm(r, axis=1), -1, 1)))
        uv[sel, 0] = np.clip(ang / 90.0, 0.0, 1.0) * 0.96 + 0.02
        uv[sel, 1] = _band_v("eye")
    return uv
