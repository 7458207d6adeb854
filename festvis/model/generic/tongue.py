"""The generic head's tongue rig: a four-channel linear basis on MakeHuman's tongue mesh.

The tongue mesh (226 vertices, riding on the jaw through the render binding) gets one
displacement field per channel of :mod:`festvis.tongue`, in cm per mm:

* tip height / tip advance: a unit translation up / forward weighted by the tip weight,
  1 over the front :data:`TIP_FULL` cm of the tongue (measured back from the apex along
  z) and falling smoothly to 0 at :data:`TIP_FADE` cm: the apex and blade move, the root
  stays in the floor of the mouth, the blade between them stretches;
* body height / body front: the same translations weighted by a Gaussian of width
  :data:`BODY_WIDTH` cm around the top of the dorsum (in z), which moves the dorsum as a
  whole and leaves the apex and root nearly in place.

Translations, not rotations, so that the basis is linear and exact at every amplitude
(the render stays one matrix product; normals a quadratic form). The limits of
:func:`festvis.model.tongue_rig.limit_tongue` come from the teeth of the same mesh: the
tip rises at most to the gum line behind the upper incisors (MakeHuman's mouth bag has no
palate vault there: the upper teeth's lingual gum is the alveolar ridge), comes forward at
most to :data:`BEHIND_TEETH` cm behind the incisors' lingual face while above their edge,
and between the teeth at most :data:`PAST_EDGE` cm past the upper incisor's edge (a
dental); the dorsum stays :data:`PALATE_CLEARANCE` cm under the roof of the mouth bag.
"""

from __future__ import annotations

import numpy as np

from ...tongue import CHANNELS
from ..tongue_rig import LIMITS, TongueRig
from .mesh import PARTS, HeadMesh
from .ramps import smoothstep

TIP_FULL = 0.6
TIP_FADE = 3.2
BODY_WIDTH = 1.3
BEHIND_TEETH = 0.08
PAST_EDGE = 0.2
PALATE_CLEARANCE = 0.3
MIDLINE = 0.3  # cm: vertices this close to x = 0 are on the midline


def tongue_rig(mesh: HeadMesh, render_rest: np.ndarray) -> TongueRig:
    """The rig of the generic head's tongue.

    Parameters
    ----------
    mesh
        The render mesh (its parts).
    render_rest
        The render vertices at alpha = 0 (V, 3), cm: where the rig's reference vertices
        and the teeth are when the channels are measured.
    """
    part = mesh.part
    tongue = np.where(part == PARTS.index("tongue"))[0]
    v = render_rest[tongue]
    mid = np.abs(v[:, 0]) < MIDLINE
    tip = int(np.where(mid)[0][np.argmax(v[mid, 2])])
    body = int(np.argmax(v[:, 1]))
    z_tip, z_body = v[tip, 2], v[body, 2]
    w_tip = 1.0 - smoothstep(((z_tip - v[:, 2]) - TIP_FULL) / (TIP_FADE - TIP_FULL))
    w_body = np.exp(-0.5 * ((v[:, 2] - z_body) / BODY_WIDTH) ** 2)
    basis = np.zeros((len(CHANNELS), len(tongue), 3))
    basis[0, :, 1] = 0.1 * w_tip
    basis[1, :, 2] = 0.1 * w_tip
    basis[2, :, 1] = 0.1 * w_body
    basis[3, :, 2] = 0.1 * w_body
    upper = render_rest[part == PARTS.index("upper_teeth")]
    up_mid = upper[np.abs(upper[:, 0]) < MIDLINE]
    edge = up_mid[np.argmin(up_mid[:, 1])]  # the upper incisors' edge
    lingual = up_mid[np.argmin(up_mid[:, 2])]  # the gum behind them: the alveolar ridge
    cavity = render_rest[part == PARTS.index("cavity")]
    roof = cavity[(np.abs(cavity[:, 0]) < MIDLINE) & (np.abs(cavity[:, 2] - z_body) < 1.0)]
    limits = {
        "tip_max_y": float(lingual[1]),
        "tip_max_z": float(lingual[2] - BEHIND_TEETH),
        "dental_max_z": float(edge[2] + PAST_EDGE),
        "incisor_edge_y": float(edge[1]),
        "body_max_y": float(roof[:, 1].max() - PALATE_CLEARANCE),
    }
    return TongueRig(channels=CHANNELS, vertices=tongue.astype(np.int64), basis=basis,
                     reference=np.array([tip, body], dtype=np.int64),
                     limits=np.array([limits[n] for n in LIMITS]))
