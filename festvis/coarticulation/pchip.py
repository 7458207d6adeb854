"""``pchip``: shape-preserving piecewise cubic Hermite interpolation (baseline).

Cubic on each interval between key frames, like ``spline``, but the slopes at the
knots are chosen by the Fritsch-Carlson rule: zero where the data have a local
extremum, otherwise a weighted harmonic mean of the neighbouring secant slopes
:math:`\\delta_{i-1}, \\delta_i`,

.. math:: \\frac{w_1 + w_2}{d_i} = \\frac{w_1}{\\delta_{i-1}} + \\frac{w_2}{\\delta_i},
   \\quad w_1 = 2h_i + h_{i-1},\\ w_2 = h_i + 2h_{i-1},

so the curve is monotone between key frames and never overshoots them: it stays
within the range of the targets. It is C1 (continuous slope) but not C2.
Held constant outside the key frames.

References
----------
Fritsch, F. N. and Carlson, R. E. (1980). Monotone piecewise cubic interpolation.
*SIAM Journal on Numerical Analysis* 17(2), 238-246.
"""

from __future__ import annotations

import numpy as np

from .base import CoarticulationModel, keyframe_knots


class PchipModel(CoarticulationModel):
    """Monotone cubic (PCHIP) interpolation between key frames (no settings)."""

    name = "pchip"

    def __init__(self) -> None:
        pass

    def _trajectory(self, segments, targets, times):
        from scipy.interpolate import PchipInterpolator

        x, y = keyframe_knots(targets)
        if len(x) == 1:
            return np.repeat(y, len(times), axis=0)
        return PchipInterpolator(x, y, axis=0, extrapolate=False)(np.clip(times, x[0], x[-1]))
