"""The articulatory generator of the generic head: an articulatory state -> displaced points.

Every point of the neutral head (model points and render vertices alike) moves by a smooth,
physically motivated displacement field built from seven articulatory gestures:

* jaw rotation (degrees) about the axis through the two condyles (x axis at ``CONDYLE``),
  carrying the chin, the lower teeth, the lower lip and, partly, the cheeks;
* jaw advance (mm, forward along z);
* lip protrusion (mm, forward, less at the commissures);
* lip spreading (mm per commissure, sideways; negative = rounding narrows the mouth);
* lip closure independent of the jaw: upper lip lowering and lower lip raising (mm), zero at
  the commissures;
* lower-lip tuck for labiodentals (mm, the lower lip moves back and up under the upper teeth);
* larynx height (mm, up).

The field is linear in every gesture except the jaw rotation (a true rotation), so the corpus
is close to, but not exactly, a linear model, like real data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .surface import MOUTH_HALF_WIDTH, MOUTH_Y

#: The condyle axis (TMJ): y, z of the x-parallel rotation axis of the jaw, cm.
CONDYLE = (-3.2, -8.2)
#: Share of lip closure done by the upper lip (the rest by the lower lip).
UPPER_CLOSURE_SHARE = 0.3
#: Direction of the lower-lip tuck (back and somewhat up), unit vector (y, z).
TUCK_DIR = np.array([0.15, -0.989])
#: Vertical extent (cm) over which the jaw's pull fades beside the commissures.
CORNER_SPREAD = 1.2
#: Vertical lip thickening per cm of lip narrowing (rounding puckers the lips), 1/cm.
PUCKER = 0.4
#: Vertical extent (cm) of the lower-lip tuck below the lip edge (the lip rolls in).
TUCK_ROLL = 0.55
#: Larynx (thyroid prominence) rest height, cm.
LARYNX_Y = -15.4


@dataclass(frozen=True)
class ArticulatoryState:
    """One articulatory configuration (physical units).

    Attributes
    ----------
    jaw_deg : jaw rotation about the condyle axis, degrees (positive opens).
    jaw_advance_mm : jaw translation forward, mm.
    protrusion_mm : lip protrusion, mm.
    spreading_mm : lateral movement of each commissure, mm (negative narrows).
    closure_mm : total lip closure independent of the jaw (upper lowering + lower raising), mm;
        negative opens the lips beyond what the jaw does.
    tuck_mm : lower-lip tuck under the upper incisors, mm.
    larynx_mm : larynx height, mm (positive up).
    """

    jaw_deg: float = 0.0
    jaw_advance_mm: float = 0.0
    protrusion_mm: float = 0.0
    spreading_mm: float = 0.0
    closure_mm: float = 0.0
    tuck_mm: float = 0.0
    larynx_mm: float = 0.0


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


@dataclass(frozen=True)
class Weights:
    """How strongly each point follows each articulator (from its neutral position)."""

    jaw: np.ndarray   # (P,) 0..1
    lip: np.ndarray   # (P,) 0..1 lip-region weight
    upper: np.ndarray  # (P,) 1 on the upper lip side, 0 lower, 0.5 at the commissures
    central: np.ndarray  # (P,) 1 at the lip midline, 0 at and beyond the commissures
    opening: np.ndarray  # (P,) the profile of the lip opening along the mouth (1 mid, 0 corner)
    lateral: np.ndarray  # (P,) x / half mouth width, clipped to +-1.3
    larynx: np.ndarray  # (P,) 0..1


def point_weights(rest: np.ndarray, side: np.ndarray,
                  soft: np.ndarray | None = None) -> Weights:
    """Articulator weights of points at neutral positions ``rest`` (P, 3) with lip ``side``.

    ``side`` is +1 for points above the mouth line, -1 below, 0 for the commissures (the
    render mesh passes +1/-1 for the two copies of the vertices along the lip seam).
    ``soft`` (P,) bool marks soft tissue; points that are not (the teeth) follow only the
    skull or the jaw, never the lips or the larynx.
    """
    x, y, z = rest[:, 0], rest[:, 1], rest[:, 2]
    ax = np.abs(x)
    xc = MOUTH_HALF_WIDTH
    # --- jaw. Between the lips the two sides part: the lower lip follows the jaw, the upper
    # lip does not, fully at the midline and less towards the commissures (``opening``, so the
    # mouth opens as a lens, not a box); over the cheeks the jaw's pull fades smoothly.
    central = np.sqrt(np.clip(1.0 - (x / xc) ** 2, 0.0, 1.0))
    opening = central**0.7
    lat = np.clip((ax - xc) / 2.9, 0.0, 1.0)
    y_mand = MOUTH_Y - 0.8 * lat  # the line above which the cheek stops following the jaw
    tau = CORNER_SPREAD + 0.8 * lat
    jaw = _smoothstep((y_mand - y) / tau + 0.5)
    inside = ax <= xc
    lower_side = np.where(side < 0, 1.0, 0.0)
    jaw = np.where(inside & (side != 0), opening * lower_side + (1 - opening) * jaw, jaw)
    jaw = np.where(side == 0, 0.5, jaw)  # the commissures
    jaw = jaw * np.clip(1.0 - (-11.6 - y) / 1.8, 0.0, 1.0)  # the neck does not follow
    jaw = jaw * _smoothstep((z + 9.0) / 2.0)  # nor the back of the head
    # --- lips
    rho = np.sqrt((x / (xc + 0.2)) ** 2 + ((y - MOUTH_Y) / 1.1) ** 2)
    lip = np.where(rho <= 1.0, 1.0, np.exp(-(((rho - 1.0) / 0.6) ** 2)))
    lip = lip * _smoothstep((z + 3.0) / 1.5)
    upper = np.where(side > 0, 1.0, np.where(side < 0, 0.0, 0.5))
    lateral = np.clip(x / xc, -1.3, 1.3)
    if soft is not None:
        lip = np.where(soft, lip, 0.0)
    larynx = np.exp(-((x / 2.2) ** 2) - ((y - LARYNX_Y) / 2.2) ** 2) * _smoothstep(z + 6.5)
    if soft is not None:
        larynx = np.where(soft, larynx, 0.0)
    return Weights(jaw=jaw, lip=lip, upper=upper, central=central, opening=opening,
                   lateral=lateral, larynx=larynx)


def jaw_motion(rest: np.ndarray, jaw_deg: float, advance_mm: float) -> np.ndarray:
    """Displacement (P, 3) cm of points rigidly attached to the jaw."""
    th = np.radians(jaw_deg)
    yc, zc = CONDYLE
    dy = rest[:, 1] - yc
    dz = rest[:, 2] - zc
    ny = dy * np.cos(th) - dz * np.sin(th)
    nz = dz * np.cos(th) + dy * np.sin(th)
    d = np.zeros_like(rest)
    d[:, 1] = ny - dy
    d[:, 2] = nz - dz + advance_mm / 10.0
    return d


def displace(rest: np.ndarray, w: Weights, s: ArticulatoryState) -> np.ndarray:
    """The points (P, 3) cm of the neutral head ``rest`` in articulatory state ``s``."""
    d = w.jaw[:, None] * jaw_motion(rest, s.jaw_deg, s.jaw_advance_mm)
    lip = w.lip
    # protrusion: forward, 60 % at the commissures
    d[:, 2] += s.protrusion_mm / 10.0 * lip * (0.6 + 0.4 * w.central)
    # spreading: commissures sideways; they slide back along the teeth when spread
    d[:, 0] += s.spreading_mm / 10.0 * lip * w.lateral
    d[:, 2] -= 0.35 * s.spreading_mm / 10.0 * lip * w.lateral**2
    # rounding puckers the lips vertically, spreading thins them
    d[:, 1] -= PUCKER * s.spreading_mm / 10.0 * lip * (rest[:, 1] - MOUTH_Y) * w.central
    # closure independent of the jaw, with the profile of the jaw's opening
    c = s.closure_mm / 10.0 * lip * w.opening
    d[:, 1] += -UPPER_CLOSURE_SHARE * c * w.upper + (1 - UPPER_CLOSURE_SHARE) * c * (1 - w.upper)
    # lower-lip tuck: the lip edge goes back and up most, the lip rolls in under the teeth
    roll = np.exp(-(((rest[:, 1] - MOUTH_Y) / TUCK_ROLL) ** 2))
    t = s.tuck_mm / 10.0 * lip * w.opening * (1 - w.upper) * roll
    d[:, 1] += t * TUCK_DIR[0]
    d[:, 2] += t * TUCK_DIR[1]
    d[:, 1] += s.larynx_mm / 10.0 * w.larynx
    return rest + d
