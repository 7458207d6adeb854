"""The smooth ramp that the generic head's fades share (texture, tongue rig, lids), and the
automatic individualization's blend of the photo into the skin colour.

Where a displacement or a colour fades out over a band (the tongue tip's reach, the lids'
pull below the brows, a tooth's enamel into its gum), festvis uses the cubic Hermite
smoothstep: 0 below the band, 1 above, and a zero slope at both ends, so the fade leaves
no crease in the mesh or the picture.
"""

from __future__ import annotations

import numpy as np


def smoothstep(t: np.ndarray) -> np.ndarray:
    """``3 t^2 - 2 t^3`` of ``t`` clipped to 0..1 (dimensionless, any shape)."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)
