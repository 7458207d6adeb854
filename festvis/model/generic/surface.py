"""The procedural neutral head surface of the generic head (cm, origin nose root).

The head is a stack of horizontal cross-sections, each an ellipse (half width ``a(y)``, front
``zf(y)``, back ``zb(y)``), parametrized by the angle ``phi`` (0 = front midline, positive
towards the speaker's left, +-pi at the back). Facial features (nose, lips, chin, eye sockets,
brows, cheekbones, Adam's apple, ears) are smooth bumps added on top. The neutral shape has the
lips closed and the teeth in occlusion.
"""

from __future__ import annotations

from functools import cache

import numpy as np

#: Height of the mouth line (stomion) and half width of the mouth (commissures), cm.
MOUTH_Y = -7.2
MOUTH_HALF_WIDTH = 2.5
#: Bottom of the neck and top of the head, cm.
Y_BOTTOM = -20.0
Y_TOP = 11.0

# Cross-section profile: y, front z at the midline (without features), back z, half width.
_PROFILE = np.array([
    [-20.0, -3.8, -10.6, 5.4],
    [-15.5, -3.4, -9.6, 4.75],
    [-12.6, -3.6, -8.9, 4.6],
    [-12.0, -2.9, -8.8, 4.4],
    [-11.5, -1.0, -8.7, 4.1],
    [-10.8, 0.0, -8.8, 4.4],
    [-9.8, 0.4, -9.0, 5.0],
    [-8.8, 0.25, -9.4, 5.35],
    [-8.0, 0.55, -9.9, 5.6],
    [-7.2, 0.78, -10.6, 5.8],
    [-6.6, 0.78, -11.6, 6.0],
    [-5.8, 0.5, -13.0, 6.4],
    [-4.5, 0.05, -14.6, 6.8],
    [-3.0, -0.2, -15.9, 7.1],
    [-1.5, -0.4, -16.8, 7.2],
    [0.0, -0.35, -17.2, 7.3],
    [1.5, 0.45, -17.4, 7.4],
    [3.0, 0.35, -17.5, 7.4],
    [5.0, -0.25, -17.2, 7.2],
    [7.0, -1.3, -16.4, 6.7],
    [9.0, -3.2, -14.8, 5.4],
    [10.3, -5.6, -12.6, 3.4],
    [11.0, -8.4, -10.0, 0.6],
])

# Nose: height above the base face along the midline, and half width, by y.
_NOSE = np.array([
    # y, height, width
    [0.9, 0.0, 0.7],
    [0.0, 0.35, 0.72],
    [-1.0, 0.85, 0.62],
    [-2.0, 1.35, 0.62],
    [-3.0, 1.85, 0.68],
    [-4.0, 2.3, 0.82],
    [-4.5, 2.42, 0.98],
    [-4.9, 2.15, 1.35],
    [-5.3, 1.3, 1.45],
    [-5.6, 0.45, 1.25],
    [-5.9, 0.0, 1.0],
])


@cache
def _splines() -> tuple:
    from scipy.interpolate import CubicSpline, PchipInterpolator

    prof = CubicSpline(_PROFILE[:, 0], _PROFILE[:, 1:], axis=0, bc_type="natural")
    nose = PchipInterpolator(_NOSE[::-1, 0], _NOSE[::-1, 1:], axis=0, extrapolate=False)
    return prof, nose


def profile(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Front z, back z and half width (cm) of the base cross-section at heights ``y``.

    A smooth (C2) spline through the profile table, so the surface has no creases.
    """
    y = np.clip(np.asarray(y, dtype=np.float64), _PROFILE[0, 0], _PROFILE[-1, 0])
    v = _splines()[0](y)
    return v[..., 0], v[..., 1], v[..., 2]


def _g(u: np.ndarray) -> np.ndarray:
    return np.exp(-u * u)


def lip_outer_y(x: np.ndarray, upper: bool) -> np.ndarray:
    """Height (cm) of the vermilion border (outer lip contour) of the neutral lips at ``x``."""
    t = np.clip(np.abs(np.asarray(x, dtype=np.float64)) / MOUTH_HALF_WIDTH, 0.0, 1.0)
    if upper:
        bow = 0.05 * _g((np.abs(x) - 0.55) / 0.35) - 0.06 * _g(np.asarray(x) / 0.3)
        return MOUTH_Y + 0.60 * (1.0 - t**2) ** 0.7 + bow * (1 - t)
    return MOUTH_Y - 0.70 * (1.0 - t**2) ** 0.8


def features(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Forward (z) relief of the facial features at frontal position (x, y), cm."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ax = np.abs(x)
    hw = _splines()[1](y)
    h = np.nan_to_num(hw[..., 0], nan=0.0)
    w = np.where(np.isnan(hw[..., 1]), 1.0, hw[..., 1])
    z = h * _g(x / w) ** 1.3
    z += 0.45 * _g((ax - 1.25) / 0.45) * _g((y + 5.0) / 0.45)  # alae
    lipx = _g(x / 2.3) ** 2 + 0.0 * x
    z += 0.36 * _g((y + 6.78) / 0.42) * lipx  # upper lip
    z += 0.42 * _g((y + 7.75) / 0.45) * lipx  # lower lip
    z -= 0.2 * _g((ax - 2.65) / 0.45) * _g((y - MOUTH_Y) / 0.45)  # mouth corners
    z -= 0.18 * _g(x / 0.22) * _g((y + 6.15) / 0.35)  # philtrum groove
    z += 0.55 * _g(x / 1.7) * _g((y + 9.9) / 1.0)  # chin
    z -= 0.25 * _g(x / 2.2) * _g((y + 8.75) / 0.35)  # mentolabial sulcus
    z -= 0.85 * _g((ax - 3.2) / 1.45) * _g((y + 0.7) / 0.95)  # eye sockets
    z += 0.55 * _g((ax - 3.15) / 0.95) * _g((y + 0.75) / 0.6)  # eyeballs / lids
    z += 0.3 * _g((ax - 2.9) / 1.5) * _g((y - 1.0) / 0.5)  # brow ridges
    z += 0.45 * _g((ax - 4.3) / 1.3) * _g((y + 2.7) / 1.0)  # cheekbones
    z += 0.45 * _g(x / 0.9) * _g((y + 15.4) / 1.1)  # Adam's apple
    return z


#: How far (cm) the jaw line rises from the chin towards the jaw angles.
JAW_RISE = 2.4


def warped_y(phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The profile height used at (phi, y): below the mouth, the sides of the face take the
    profile of lower heights, so the jaw line rises from the chin towards the ears."""
    phi = np.asarray(phi, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    s = np.where(np.abs(phi) <= np.pi / 2, np.sin(phi) ** 2, 1.0)
    t = np.clip((-8.2 - y) / 2.5, 0.0, 1.0)
    return y - JAW_RISE * s * t * t * (3 - 2 * t)


def surface(phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Neutral head surface points (..., 3) at angles ``phi`` (rad) and heights ``y`` (cm)."""
    phi = np.asarray(phi, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    zf, zb, a = profile(warped_y(phi, y))
    c = 0.5 * (zf + zb)
    b = np.where(np.cos(phi) >= 0, zf - c, c - zb)
    x = a * np.sin(phi)
    z = c + b * np.cos(phi)
    front = np.clip(np.cos(phi), 0.0, 1.0)
    z = z + features(x, y) * front
    # ears: flaps standing out at the sides
    ear = 0.9 * _g((y + 2.4) / 1.5) * _g((np.abs(phi) - 1.72) / 0.16)
    x = x + np.sign(phi) * ear
    return np.stack([x, y, z], axis=-1)


def front_phi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The angle ``phi`` of the front-half surface point with frontal coordinate ``x`` at ``y``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    _, _, a = profile(y)
    phi = np.arcsin(np.clip(x / a, -0.999, 0.999))
    for _ in range(12):  # the half width depends on phi below the mouth (warped_y)
        _, _, a = profile(warped_y(phi, y))
        phi = 0.5 * phi + 0.5 * np.arcsin(np.clip(x / a, -0.999, 0.999))
    return phi


def jaw_border_y(phi: np.ndarray, level: float = -11.4) -> np.ndarray:
    """Height of the jaw line (the profile height ``level``, under the chin) at angle ``phi``."""
    y = np.full_like(np.asarray(phi, dtype=np.float64), level)
    for _ in range(30):
        y = y + 0.5 * (level - warped_y(phi, y))
    return y


def front_point(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Surface point (..., 3) on the front of the face at frontal position (x, y)."""
    y = np.asarray(y, dtype=np.float64)
    return surface(front_phi(x, y), y + 0 * np.asarray(x))
