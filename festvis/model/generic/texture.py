"""The procedural texture of the generic head (skin, lips, brows, eyes, hair, teeth, mouth).

Painted in texture space: every skin texel is mapped back to its neutral surface point
(:func:`mesh.skin_params`), and colours are functions of that point's position, so the painted
lips, eyes and brows sit exactly on the geometry. Deterministic (seeded noise).
"""

from __future__ import annotations

import numpy as np

from .mesh import MOUTH_UV, SKIN_V, TEETH_UV, TONGUE_UV, skin_params
from .surface import MOUTH_HALF_WIDTH, lip_outer_y, surface

SKIN = np.array([222, 178, 150], dtype=np.float64)
LIP = np.array([178, 92, 92], dtype=np.float64)
HAIR = np.array([62, 42, 30], dtype=np.float64)
BROW = np.array([70, 50, 38], dtype=np.float64)
SCLERA = np.array([236, 232, 226], dtype=np.float64)
IRIS = np.array([96, 72, 50], dtype=np.float64)
PUPIL = np.array([16, 12, 12], dtype=np.float64)
TOOTH = np.array([240, 236, 220], dtype=np.float64)
GUM = np.array([196, 108, 110], dtype=np.float64)
MUCOSA = np.array([176, 84, 92], dtype=np.float64)
DARK = np.array([22, 8, 10], dtype=np.float64)
TONGUE = np.array([168, 78, 84], dtype=np.float64)


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], cell: int) -> np.ndarray:
    """Value noise in [-1, 1], smooth over ``cell`` texels (bilinear)."""
    h, w = shape
    g = rng.uniform(-1, 1, size=(h // cell + 2, w // cell + 2))
    yy = np.arange(h) / cell
    xx = np.arange(w) / cell
    y0 = np.floor(yy).astype(int)
    x0 = np.floor(xx).astype(int)
    fy = (yy - y0)[:, None]
    fx = (xx - x0)[None, :]
    a = g[y0][:, x0]
    b = g[y0][:, x0 + 1]
    c = g[y0 + 1][:, x0]
    d = g[y0 + 1][:, x0 + 1]
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def _mix(base: np.ndarray, color: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    a = np.clip(alpha, 0.0, 1.0)[..., None]
    return base * (1 - a) + color * a


def _soft(d: np.ndarray, width: float) -> np.ndarray:
    """1 inside (d < 0), 0 outside, with a soft edge of ``width``."""
    return np.clip(0.5 - d / width, 0.0, 1.0)


def make_texture(size: int = 1024, seed: int = 7) -> np.ndarray:
    """The texture image (size, size, 3) uint8, row 0 at the top (v = 1)."""
    rng = np.random.default_rng(seed)
    v = 1.0 - (np.arange(size) + 0.5) / size
    u = (np.arange(size) + 0.5) / size
    uu, vv = np.meshgrid(u, v)
    img = np.tile(SKIN, (size, size, 1))
    n1 = _smooth_noise(rng, (size, size), 48)
    n2 = _smooth_noise(rng, (size, size), 6)
    n3 = _smooth_noise(rng, (size, size), 2)
    skin = vv < SKIN_V
    phi, y = skin_params(uu, vv)
    p = surface(phi, y)
    x = p[..., 0]
    ax = np.abs(x)
    front = np.abs(phi) < np.pi / 2
    img = img * (1 + 0.035 * n1[..., None] + 0.02 * n2[..., None])
    # cheeks a little redder, the eye region a little darker
    blush = np.exp(-(((ax - 3.6) / 1.4) ** 2) - ((y + 4.3) / 1.3) ** 2) * front
    img = _mix(img, np.array([214, 150, 135]), 0.35 * blush)
    shade = np.exp(-(((ax - 3.1) / 1.8) ** 2) - ((y + 0.7) / 1.0) ** 2) * front
    img = img * (1 - 0.08 * shade[..., None])
    ear = np.exp(-((np.abs(phi) - 1.72) / 0.14) ** 2 - ((y + 2.4) / 1.6) ** 2)
    img = _mix(img, np.array([212, 150, 130]), 0.4 * ear)
    # lips: between the outer contours
    xl = np.clip(x, -MOUTH_HALF_WIDTH, MOUTH_HALF_WIDTH)
    yu = lip_outer_y(xl, True)
    yl = lip_outer_y(xl, False)
    d_lip = np.maximum(y - yu, yl - y)
    d_lip = np.where(ax <= MOUTH_HALF_WIDTH, d_lip, np.maximum(d_lip, (ax - MOUTH_HALF_WIDTH)))
    lip_a = _soft(d_lip, 0.09) * front
    img = _mix(img, LIP * (1 + 0.05 * n3[..., None]), lip_a)
    # nostrils
    nos = np.exp(-(((ax - 0.55) / 0.32) ** 2) - ((y + 5.5) / 0.13) ** 2) * front
    img = _mix(img, np.array([90, 50, 45]), 0.9 * nos)
    # brows
    t = np.clip((ax - 1.2) / 3.5, 0, 1)
    yb = 0.45 + 0.4 * np.sin(np.pi * np.clip(t, 0, 1) * 0.9)
    half = 0.2 * (1 - 0.6 * t)
    brow = _soft(np.abs(y - yb) - half, 0.08) * (ax > 1.15) * (ax < 4.8) * front
    img = _mix(img, BROW * (1 + 0.25 * n3[..., None]), 0.92 * brow)
    # eyes: almond-shaped openings with sclera, iris, pupil and a dark lid line
    ex, ey = 3.1, -0.72
    dx = (ax - ex) / 1.3
    top = ey + 0.42 * np.sqrt(np.clip(1 - dx**2, 0, 1))
    bot = ey - 0.32 * np.sqrt(np.clip(1 - dx**2, 0, 1))
    d_eye = np.maximum(np.maximum(y - top, bot - y), np.abs(dx) - 1)
    eye = _soft(d_eye * 3, 0.08) * front
    r_iris = np.hypot(ax - 3.05, y - (ey + 0.02))
    col = _mix(np.broadcast_to(SCLERA, img.shape).copy(), IRIS * (0.8 + 0.35 * (
        r_iris / 0.48))[..., None], _soft(r_iris - 0.46, 0.04))
    col = _mix(col, PUPIL, _soft(r_iris - 0.19, 0.03))
    img = _mix(img, col, eye)
    lid = _soft(np.abs(y - top) - 0.035, 0.03) * (np.abs(dx) < 1.02) * front
    img = _mix(img, np.array([60, 40, 36]), 0.85 * lid)
    crease = np.exp(-((y - top - 0.32) / 0.05) ** 2) * (np.abs(dx) < 0.9) * front
    img = _mix(img, img * 0.85, 0.6 * crease)
    # hair
    yh = np.interp(np.abs(phi), [0, 0.8, 1.25, 1.45, 1.62, 1.95, 2.3, np.pi],
                   [6.4, 5.7, 4.2, 0.8, 2.6, 0.5, -6.0, -6.5])
    hair = np.clip((y - yh) / 0.35 + 0.5, 0, 1)
    img = _mix(img, HAIR * (1 + 0.25 * n3[..., None] + 0.1 * n2[..., None]), hair)
    img = np.where(skin[..., None], img, np.broadcast_to(SKIN, img.shape))
    # teeth strip
    u0, u1, v0, v1 = TEETH_UV
    teeth = (uu >= u0 - 0.01) & (uu <= u1 + 0.01) & (vv >= v0 - 0.004)
    xt = -2.3 + 4.6 * (uu - u0) / (u1 - u0)
    bounds = np.array([-2.05, -1.55, -0.85, -0.42, 0.0, 0.42, 0.85, 1.55, 2.05])
    gap = np.min(np.abs(xt[..., None] - bounds), axis=-1)
    tcol = _mix(np.broadcast_to(TOOTH, img.shape).copy(), TOOTH * 0.7, _soft(gap - 0.02, 0.03))
    rel = (vv - v0) / (v1 - v0)
    tcol = _mix(tcol, GUM, np.clip((rel - 0.9) / 0.08, 0, 1))
    img = np.where(teeth[..., None], tcol, img)
    # mouth strip: mucosa at the lip edge to dark inside
    m0, m1, w0, _ = MOUTH_UV
    mouth = (uu >= m0 - 0.01) & (vv >= w0 - 0.004)
    depth = np.clip((uu - m0) / (m1 - m0), 0, 1)
    mcol = _mix(np.broadcast_to(MUCOSA, img.shape).copy(), DARK, np.clip(depth / 0.4, 0, 1))
    img = np.where(mouth[..., None], mcol, img)
    # tongue patch: pink, darker towards the back
    g0, g1, h0, h1 = TONGUE_UV
    tongue = (uu >= g0 - 0.004) & (uu <= g1 + 0.004) & (vv >= h0 - 0.004)
    back = np.clip((vv - h0) / (h1 - h0), 0, 1)
    tcol = TONGUE * (1 + 0.06 * n3[..., None]) * (1 - 0.45 * back[..., None])
    img = np.where(tongue[..., None], tcol, img)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)
