"""The render mesh of the generic head: the MakeHuman head as it is, with parts and colours.

The skin (face, ears, lids, neck, shoulders) and MakeHuman's oral cavity (a bag behind the
lips, one surface with the face), the eyeballs, the upper and lower teeth with their gums and
the tongue. Every vertex gets a part, a lip side (which model points it may follow) and texture
coordinates into the palette texture of :mod:`texture` (a colour per vertex, blended across
triangles).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from .anatomy import Anatomy, anatomy
from .makehuman import HeadSource, load_source
from .texture import vertex_uv

PARTS = ("skin", "cavity", "upper_teeth", "lower_teeth", "tongue", "eyes")
#: The tongue's rest position, moved from MakeHuman's (against the palate) down onto the floor
#: of the mouth behind the lower teeth (cm: y, z), as in the rest position and the open vowels.
TONGUE_DROP = (-0.45, -0.1)


@dataclass(frozen=True)
class HeadMesh:
    """The neutral render mesh.

    Attributes
    ----------
    vertices : (V, 3) cm; faces : (F, 3) int32 (counter-clockwise from the visible side);
    uv : (V, 2); side : (V,) int (+1 upper lip side, -1 lower, 0 neither/commissure);
    part : (V,) int index into :data:`PARTS`.
    """

    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    side: np.ndarray
    part: np.ndarray


def _outward(v: np.ndarray, faces: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """Faces of a closed convex-ish part (an eyeball) wound to face away from its centre."""
    f = faces.copy()
    in_part = sel[f].all(axis=1)
    c = v[sel].mean(axis=0)
    a, b, d = (v[f[:, i]] for i in range(3))
    n = np.cross(b - a, d - a)
    inward = in_part & (np.einsum("ij,ij->i", n, a - c) < 0)
    f[inward] = f[inward][:, [0, 2, 1]]
    return f


def build_mesh(src: HeadSource | None = None, anat: Anatomy | None = None, *,
               occlusion: bool = True) -> HeadMesh:
    """The render mesh of the generic head (deterministic).

    ``occlusion=False`` leaves out the baked ambient occlusion of the inside of the mouth
    (the cavity and tongue then darken with the distance from the lips).
    """
    own = src is not None or anat is not None
    src = load_source() if src is None else src
    anat = anatomy() if anat is None else anat
    v = src.vertices.copy()
    tongue = src.part_mask("tongue")
    v[tongue, 1] += TONGUE_DROP[0]
    v[tongue, 2] += TONGUE_DROP[1]
    part = np.full(len(v), PARTS.index("skin"), dtype=np.int64)
    part[anat.cavity] = PARTS.index("cavity")
    for name in ("upper_teeth", "lower_teeth", "tongue"):
        part[src.part_mask(name)] = PARTS.index(name)
    eyes = src.part_mask("eye_left") | src.part_mask("eye_right")
    part[eyes] = PARTS.index("eyes")
    faces = src.faces
    for name in ("eye_left", "eye_right"):
        faces = _outward(v, faces, src.part_mask(name))
    ao = None
    if occlusion:
        ao = mouth_occlusion(v, faces, part, src, anat) if own else _stored_occlusion()
    return HeadMesh(vertices=v, faces=faces.astype(np.int32),
                    uv=vertex_uv(src, anat, part, PARTS, ao), side=anat.side.copy(), part=part)


#: The open mouth the inside's ambient occlusion is baked in: as for /a/ (jaw 10 degrees, the
#: lips about 15 mm apart).
OCCLUSION_POSE = {"jaw_deg": 10.0, "closure_mm": -2.0}


def mouth_occlusion(v: np.ndarray, faces: np.ndarray, part: np.ndarray, src: HeadSource,
                    anat: Anatomy) -> np.ndarray:
    """(V,) ambient occlusion of the cavity, teeth and tongue with the mouth open (1 elsewhere).

    See :mod:`festvis.model.generic.occlusion`; the head is opened by the articulatory
    generator (:data:`OCCLUSION_POSE`).
    """
    from .articulation import ArticulatoryState, displace, make_fields
    from .occlusion import ambient_occlusion

    f = make_fields(src, anat)
    opened = v + displace(f, ArticulatoryState(**OCCLUSION_POSE)) - f.rest
    inside = np.isin(part, [PARTS.index(n) for n in ("cavity", "upper_teeth", "lower_teeth",
                                                     "tongue")])
    centre = np.array([0.0, anat.mouth_y, 0.0])
    return ambient_occlusion(opened, faces, inside, centre)


@cache
def _stored_occlusion() -> np.ndarray:
    """:func:`mouth_occlusion` of the stored head (computed once; a few seconds)."""
    src = load_source()
    anat = anatomy()
    return _occlusion_of(src, anat)


def _occlusion_of(src: HeadSource, anat: Anatomy) -> np.ndarray:
    mesh = build_mesh(src, anat, occlusion=False)
    return mouth_occlusion(mesh.vertices, mesh.faces, mesh.part, src, anat)
