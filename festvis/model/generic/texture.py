"""The colours of the generic head: a small palette texture and a texture coordinate per vertex.

MakeHuman ships no skin texture (the anny wheel has only greyscale region masks), so colours
are painted per vertex from the geometry and stored as texture coordinates into a palette
image of bands: skin (one axis towards lip red, the other towards hair), the oral mucosa and
the tongue (each from lit to dark by the vertex's ambient occlusion, :mod:`occlusion`, so the
inside of the mouth is as dark as the light reaching it through the lips makes it), the teeth
(a small picture: along the arch, incisors to molars, with a dark line between neighbouring
teeth and darker towards the back; across, the biting edge, the enamel and the gum) and the
eye (a picture of the eye seen along its axis: sclera darkening towards the corners, a
limbal ring, the iris with radial streaks, the pupil, and a catchlight where the default key
light is reflected for a camera in front). The renderer blends the coordinates across each
triangle and samples the palette per pixel, so the teeth and the iris get detail the coarse
MakeHuman helper meshes (68 vertices per arch, 72 per eye) do not have. Deterministic.
"""

from __future__ import annotations

import numpy as np

from .anatomy import Anatomy
from .makehuman import HeadSource
from .ramps import smoothstep

SKIN = np.array([226, 178, 150], dtype=np.float64)
LIP = np.array([196, 122, 116], dtype=np.float64)
HAIR = np.array([58, 42, 32], dtype=np.float64)
SCLERA = np.array([236, 232, 226], dtype=np.float64)
IRIS = np.array([92, 70, 48], dtype=np.float64)
PUPIL = np.array([14, 10, 10], dtype=np.float64)
TOOTH = np.array([238, 234, 218], dtype=np.float64)
GUM = np.array([200, 110, 112], dtype=np.float64)
MUCOSA = np.array([176, 84, 90], dtype=np.float64)
DARK = np.array([22, 7, 10], dtype=np.float64)
TONGUE = np.array([192, 104, 108], dtype=np.float64)
TONGUE_BACK = np.array([30, 10, 14], dtype=np.float64)
ENAMEL_EDGE = np.array([214, 216, 214], dtype=np.float64)
GAP = np.array([70, 52, 46], dtype=np.float64)
LIMBUS = np.array([44, 32, 24], dtype=np.float64)
CATCHLIGHT = np.array([255, 255, 255], dtype=np.float64)

#: The eye picture: iris and pupil radii as fractions of the eyeball's radius seen along its
#: axis (an iris 11.7 mm across on MakeHuman's 3 cm eyeball: sin 23 deg; a pupil of 3.5 mm in
#: room light), and the catchlight: where the default key light (from the upper left of the
#: camera) is mirrored for a camera in front, and its radius.
IRIS_R = 0.39
PUPIL_R = 0.12
CATCH_AT = (-0.16, 0.21)
CATCH_R = 0.065
#: Mesiodistal widths (mm) of the teeth from the midline back (incisors, canine, premolars,
#: molars), for the lines between neighbouring teeth.
TOOTH_WIDTHS_MM = (8.5, 6.5, 7.5, 7.0, 6.5, 10.0, 9.0)
#: The AO that counts as fully lit (the mouth's edge at the lips gets about this much).
AO_LIT = 0.6

#: Bands of the palette (v ranges, v up): skin takes half, then mucosa, teeth, tongue, eye.
BANDS = {"skin": (0.0, 0.5), "mucosa": (0.5, 0.625), "teeth": (0.625, 0.75),
         "tongue": (0.75, 0.875), "eye": (0.875, 1.0)}


def _band_v(name: str) -> float:
    a, b = BANDS[name]
    return 0.5 * (a + b)


#: The eye picture's square in the eye band: u from 0 to this (as wide as the band is tall).
EYE_U = 0.125


def _teeth_picture(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Colours (len(t), len(s), 3): ``s`` along the arch (0 midline .. 1 back), ``t`` across
    (0 the biting edge .. 1 the top of the gum)."""
    ss, tt = s[None, :], t[:, None]
    edges = np.cumsum(TOOTH_WIDTHS_MM) / sum(TOOTH_WIDTHS_MM)
    to_gap = np.min(np.abs(ss[..., None] - np.r_[0.0, edges][None, None]), axis=-1)
    gap = np.exp(-((to_gap / 0.011) ** 2))[..., None]
    # a tooth's crown rounds off towards the gum between teeth (the papillae)
    crown = 0.55 - 0.12 * gap[..., 0]
    enamel = TOOTH * (1 - smoothstep(1 - tt / 0.12))[..., None] + ENAMEL_EDGE * smoothstep(
        1 - tt / 0.12)[..., None]
    enamel = enamel * (1 - 0.85 * gap) + GAP * 0.85 * gap
    gum = smoothstep((tt - crown) / 0.08 + 0.5)[..., None]
    colour = enamel * (1 - gum) + GUM * gum
    return colour * (1.0 - 0.72 * smoothstep(ss / 1.0) ** 0.8)[..., None]


def _eye_picture(n: int) -> np.ndarray:
    """The eye seen along its axis, (n, n, 3): x right, y up, the eyeball's radius = 1."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    x, y = np.meshgrid(c, -c)
    r = np.hypot(x, y)
    ang = np.arctan2(y, x)
    streak = 0.85 + 0.15 * np.cos(23 * ang) * np.cos(9 * ang + 3 * r)
    iris = IRIS * streak[..., None] * (0.75 + 0.45 * (r / IRIS_R))[..., None]
    iris = iris * (1 - smoothstep((r - 0.8 * IRIS_R) / (0.2 * IRIS_R))[..., None]) + LIMBUS * \
        smoothstep((r - 0.8 * IRIS_R) / (0.2 * IRIS_R))[..., None]
    sclera = SCLERA * (1.0 - 0.3 * smoothstep((r - 0.45) / 0.55))[..., None]
    img = np.where((r < IRIS_R)[..., None], iris, sclera)
    pupil = smoothstep((PUPIL_R - r) / 0.02 + 0.5)[..., None]
    img = img * (1 - pupil) + PUPIL * pupil
    catch = smoothstep((CATCH_R - np.hypot(x - CATCH_AT[0], y - CATCH_AT[1])) / 0.02 + 0.5)
    return img * (1 - catch[..., None]) + CATCHLIGHT * catch[..., None]


def make_texture(size: int = 512) -> np.ndarray:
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
            img[rows] = _teeth_picture(u, (v[rows] - a) / (b - a))
        elif name == "tongue":
            img[rows] = TONGUE * (1 - uu) + TONGUE_BACK * uu
        else:
            n = int(rows.sum())
            img[rows] = SCLERA * 0.7
            img[np.where(rows)[0][:, None], np.arange(n)[None, :]] = _eye_picture(n)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def _darkness(ao: np.ndarray) -> np.ndarray:
    """Palette coordinate 0 (lit) .. 1 (dark) of an ambient occlusion."""
    return 1.0 - np.clip(ao / AO_LIT, 0.0, 1.0) ** 0.8


def _hair(v: np.ndarray) -> np.ndarray:
    """How much hair colour a skin vertex takes: scalp above the hairline, and the brows."""
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    ax = np.abs(x)
    # hairline: high on the forehead, down over the temples to above the ears, low at the nape
    line = np.interp(z, [-16.0, -12.0, -9.5, -6.5, -3.0, 0.0],
                     [-6.5, -4.0, 1.8, 3.2, 4.6, 5.0])
    ear = (ax > 6.2) & (y < 1.5) & (z > -11.5)
    scalp = smoothstep((y - line) / 0.8 + 0.5) * ~ear
    brow_y = 1.05 - 0.12 * ((ax - 2.9) / 1.6) ** 2
    brow = (np.exp(-(((y - brow_y) / 0.28) ** 2)) * smoothstep((ax - 1.1) / 0.4)
            * smoothstep((4.9 - ax) / 0.5) * (z > -3.0)) * 0.85
    return np.maximum(scalp, brow)


def vertex_uv(src: HeadSource, anat: Anatomy, part: np.ndarray,
              parts: tuple[str, ...], occlusion: np.ndarray | None = None) -> np.ndarray:
    """Texture coordinates (V, 2) of every vertex into :func:`make_texture`'s palette.

    ``occlusion`` is the (V,) ambient occlusion of the inside of the mouth
    (:func:`festvis.model.generic.occlusion.ambient_occlusion`); without it the cavity and the
    tongue darken with the distance from the lips instead.
    """
    from scipy.sparse.csgraph import dijkstra

    from .anatomy import _edges, _graph

    v = src.vertices
    uv = np.zeros((len(v), 2))
    skin = part == parts.index("skin")
    # lips: inside the vermilion border over the front of the mouth
    t = np.clip(np.abs(v[:, 0]) / anat.mouth_half_width, 0.0, 1.0)
    up = anat.mouth_y + 0.75 * (1 - t**2) ** 0.7
    lo = anat.mouth_y - 0.9 * (1 - t**2) ** 0.8
    lip = np.where(v[:, 1] >= anat.mouth_y, smoothstep((up - v[:, 1]) / 0.15 + 0.5),
                   smoothstep((v[:, 1] - lo) / 0.15 + 0.5))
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
    tg = part == parts.index("tongue")
    if occlusion is None:
        uv[cav, 0] = 0.02 + 0.96 * smoothstep(np.nan_to_num(d[cav], posinf=9.0) / 0.4)
        zt = v[tg, 2]
        uv[tg, 0] = 0.02 + 0.96 * smoothstep((zt.max() - zt) / 1.5)
    else:
        uv[cav, 0] = 0.02 + 0.96 * _darkness(occlusion[cav])
        uv[tg, 0] = 0.02 + 0.96 * _darkness(occlusion[tg])
    uv[cav, 1] = _band_v("mucosa")
    uv[tg, 1] = _band_v("tongue")
    for name, sign in (("upper_teeth", 1.0), ("lower_teeth", -1.0)):
        sel = part == parts.index(name)
        uv[sel] = _teeth_uv(v[sel], sign)
    for name in ("eye_left", "eye_right"):
        sel = src.part_mask(name)
        uv[sel] = _eye_uv(v[sel])
    return uv


def _teeth_uv(v: np.ndarray, sign: float) -> np.ndarray:
    """Coordinates of an arch's vertices (upper: ``sign`` 1, lower -1) in the teeth picture.

    Along the arch: the polar angle about a point 4 cm behind the incisors, 0 at the midline
    and 1 at the back end; across: the height above the biting edge over the crown and gum
    (1.2 cm upper, 1.0 cm lower).
    """
    a, b = BANDS["teeth"]
    front = v[:, 2].max()
    ang = np.arctan2(np.abs(v[:, 0]), v[:, 2] - (front - 4.0))
    s = ang / ang.max()
    edge = v[:, 1].min() if sign > 0 else v[:, 1].max()
    t = np.clip(sign * (v[:, 1] - edge) / (1.2 if sign > 0 else 1.0), 0.0, 1.0)
    return np.stack([0.01 + 0.98 * s, a + (b - a) * (0.01 + 0.98 * t)], axis=1)


def _eye_uv(v: np.ndarray) -> np.ndarray:
    """Coordinates of an eyeball's vertices in the eye picture (seen along +z, its axis).

    The front half is projected along the axis; the back half onto the picture's rim (sclera),
    so no triangle across the equator picks up the iris.
    """
    a, b = BANDS["eye"]
    r = v - v.mean(axis=0)
    radius = np.linalg.norm(r, axis=1).max()
    xy = r[:, :2] / radius
    back = r[:, 2] < 0
    xy[back] /= np.maximum(np.linalg.norm(xy[back], axis=1, keepdims=True), 1e-9)
    xy = np.clip(xy, -0.98, 0.98)
    return np.stack([EYE_U * 0.5 * (1 + xy[:, 0]), a + (b - a) * 0.5 * (1 + xy[:, 1])], axis=1)
