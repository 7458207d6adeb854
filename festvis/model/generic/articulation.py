"""The articulatory generator of the generic head: an articulatory state -> displaced vertices.

Every vertex of the MakeHuman head (the model points are some of them) moves by a sum of
gesture fields, each in physical units:

* jaw rotation (degrees) about the condyle axis fitted to MakeHuman's ``jawOpen`` unit, each
  vertex following it by its jaw weight (:mod:`anatomy`: fading over the cheeks and under the
  chin, none on the neck); a true rotation, so the corpus is close to, but not exactly, linear;
* jaw advance (mm, forward, with the same weights);
* lip protrusion (mm): the face units ``mouthPucker`` + ``mouthFunnel`` (rounding: the lips
  go forward and the mouth narrows), scaled so that the midline lips advance by 1 mm per mm;
* lip spreading (mm per commissure): ``mouthStretchLeft`` + ``mouthStretchRight``, scaled by
  the commissure's sideways movement (negative = the inverse, narrowing);
* lip closure independent of the jaw (mm of midline aperture): ``mouthClose``;
* lip press (0..1): ``mouthPressLeft`` + ``mouthPressRight`` (bilabials press the lips);
* lower-lip tuck (mm): ``mouthRollLower`` (the lower lip rolls in under the upper teeth),
  scaled by the midline lower lip's movement;
* upper-lip raise (mm): ``mouthUpperUpLeft`` + ``mouthUpperUpRight``, scaled so that the
  midline upper lip rises 1 mm per mm (open and spread vowels bare the upper incisors);
* larynx height (mm, up): a smooth bump on the front of the neck (the face units have none).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cache

import numpy as np

from .anatomy import LOWER_LIP_MID, UPPER_LIP_MID, Anatomy, anatomy, rigid_jaw
from .makehuman import HeadSource, load_source

#: Larynx (thyroid cartilage) rest position on the front of the neck, cm (y, z), and the
#: extent of the skin that follows it (cm: across, along the neck).
LARYNX = (-14.3, -8.0)
LARYNX_EXTENT = (1.6, 2.2)


@dataclass(frozen=True)
class ArticulatoryState:
    """One articulatory configuration (physical units).

    Attributes
    ----------
    jaw_deg : jaw rotation about the condyle axis, degrees (positive opens).
    jaw_advance_mm : jaw translation forward, mm.
    protrusion_mm : lip protrusion, mm.
    spreading_mm : lateral movement of each commissure, mm (negative narrows).
    closure_mm : lip closure independent of the jaw, mm of midline aperture; negative opens
        the lips beyond what the jaw does.
    press : lip press, 0..1 (the face units' weight).
    tuck_mm : lower-lip tuck under the upper incisors, mm.
    larynx_mm : larynx height, mm (positive up).
    raise_mm : upper-lip raise at the midline, mm (positive up).
    """

    jaw_deg: float = 0.0
    jaw_advance_mm: float = 0.0
    protrusion_mm: float = 0.0
    spreading_mm: float = 0.0
    closure_mm: float = 0.0
    press: float = 0.0
    tuck_mm: float = 0.0
    larynx_mm: float = 0.0
    raise_mm: float = 0.0


GESTURES = tuple(f.name for f in fields(ArticulatoryState))


@dataclass(frozen=True)
class Fields:
    """Per-vertex gesture fields of a set of vertices (cm per unit of each gesture).

    Attributes
    ----------
    rest : (V, 3) neutral positions, cm.
    jaw : (V,) jaw weight.
    condyle : (y, z) of the jaw axis.
    protrusion, spreading, closure, press, tuck, larynx, lip_raise : (V, 3) displacement per
        mm (per unit for ``press``), cm.
    """

    rest: np.ndarray
    jaw: np.ndarray
    condyle: tuple[float, float]
    protrusion: np.ndarray
    spreading: np.ndarray
    closure: np.ndarray
    press: np.ndarray
    tuck: np.ndarray
    larynx: np.ndarray
    lip_raise: np.ndarray

    def rows(self, idx: np.ndarray) -> Fields:
        """The fields of a subset of the vertices."""
        return Fields(rest=self.rest[idx], jaw=self.jaw[idx], condyle=self.condyle,
                      **{n: getattr(self, n)[idx] for n in
                         ("protrusion", "spreading", "closure", "press", "tuck", "larynx",
                          "lip_raise")})

    @property
    def lip(self) -> np.ndarray:
        """(V,) how much a vertex moves with the lip gestures, relative to the most moved."""
        m = (np.linalg.norm(self.protrusion, axis=1) + np.linalg.norm(self.closure, axis=1)
             + np.linalg.norm(self.tuck, axis=1))
        return m / m.max()

    @property
    def larynx_weight(self) -> np.ndarray:
        """(V,) the share of the larynx movement a vertex follows."""
        return self.larynx[:, 1] * 10.0


def make_fields(src: HeadSource | None = None, anat: Anatomy | None = None) -> Fields:
    """The gesture fields of every vertex of the MakeHuman head."""
    src = load_source() if src is None else src
    anat = anatomy() if anat is None else anat
    u = src.units
    idx = {int(k): i for i, k in enumerate(src.source_index)}
    ul, ll = idx[UPPER_LIP_MID], idx[LOWER_LIP_MID]
    cl = anat.commissures[1]
    vv = src.vertices
    nose_base = (src.part_mask("skin") & ~anat.cavity & (vv[:, 1] > anat.mouth_y + 1.2)
                 & (vv[:, 1] < anat.mouth_y + 3.2) & (np.abs(vv[:, 0]) < 2.6))
    prot = _smoothed(0.5 * (u["mouthPucker"] + u["mouthFunnel"]), src, nose_base)
    prot = prot * (0.1 / (0.5 * (prot[ul, 2] + prot[ll, 2])))
    spread = u["mouthStretchLeft"] + u["mouthStretchRight"]
    spread = spread * (0.1 / spread[cl, 0])
    close = u["mouthClose"]
    close = close * (0.1 / (close[ll, 1] - close[ul, 1]))
    press = u["mouthPressLeft"] + u["mouthPressRight"]
    chin_fold = (src.part_mask("skin") & ~anat.cavity & (vv[:, 1] < anat.mouth_y - 0.9)
                 & (vv[:, 1] > anat.mouth_y - 3.0) & (np.abs(vv[:, 0]) < 2.6))
    tuck = _smoothed(u["mouthRollLower"], src, chin_fold)
    tuck = tuck * (0.1 / float(np.linalg.norm(tuck[ll])))
    corners = (src.part_mask("skin") & ~anat.cavity & (np.abs(vv[:, 1] - anat.mouth_y) < 0.8)
               & (np.abs(vv[:, 0]) > anat.mouth_half_width - 0.2)
               & (np.abs(vv[:, 0]) < anat.mouth_half_width + 1.2))
    lift = _smoothed(u["mouthUpperUpLeft"] + u["mouthUpperUpRight"], src, corners)
    lift = lift * (0.1 / lift[ul, 1])
    v = src.vertices
    skin = src.part_mask("skin") & ~anat.cavity
    lar = np.exp(-((v[:, 0] / LARYNX_EXTENT[0]) ** 2) - ((v[:, 1] - LARYNX[0])
                                                        / LARYNX_EXTENT[1]) ** 2)
    lar = lar * np.clip((v[:, 2] - (LARYNX[1] - 2.5)) / 2.0, 0.0, 1.0) * skin
    larynx = np.zeros_like(v)
    larynx[:, 1] = 0.1 * lar
    return Fields(rest=v.copy(), jaw=anat.jaw_weight.copy(), condyle=anat.condyle,
                  protrusion=prot, spreading=spread, closure=close, press=press, tuck=tuck,
                  larynx=larynx, lip_raise=lift)


#: Smoothing of the rounding field between the lips and the nose, of the tuck field between
#: the lower lip and the chin and of the upper-lip raise round the mouth corners (iterations,
#: step): at the protrusion of /u:/, the tuck of /ufu/ and the raise of /a:/ the face units
#: would fold the skin at the base of the nostrils, at the lower vermilion border and
#: beside the corners otherwise.
SMOOTHING = (40, 0.5)


def _smoothed(d: np.ndarray, src: HeadSource, free: np.ndarray) -> np.ndarray:
    """``d`` with its ``free`` rows replaced by Laplacian smoothing (the others held)."""
    from scipy import sparse

    from .anatomy import _edges

    e = _edges(src.faces)
    n = len(d)
    a = sparse.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]],
                                                 np.r_[e[:, 1], e[:, 0]])), shape=(n, n)).tocsr()
    deg = np.asarray(a.sum(axis=1)).ravel()
    out = d.copy()
    it, step = SMOOTHING
    for _ in range(it):
        avg = (a @ out) / np.maximum(deg, 1)[:, None]
        out[free] += step * (avg[free] - out[free])
    return out


@cache
def head_fields() -> Fields:
    """:func:`make_fields` of the stored head (computed once)."""
    return make_fields()


def displace(f: Fields, s: ArticulatoryState) -> np.ndarray:
    """The vertices (V, 3) cm of ``f.rest`` in articulatory state ``s``."""
    d = f.jaw[:, None] * rigid_jaw(f.rest, f.condyle, s.jaw_deg)
    d[:, 2] += f.jaw * s.jaw_advance_mm / 10.0
    d += (s.protrusion_mm * f.protrusion + s.spreading_mm * f.spreading
          + s.closure_mm * f.closure + s.press * f.press + s.tuck_mm * f.tuck
          + s.larynx_mm * f.larynx + s.raise_mm * f.lip_raise)
    return f.rest + d
