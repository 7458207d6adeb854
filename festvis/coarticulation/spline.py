"""``spline``: a cubic spline through the key frames, as in the paper.

The paper (Niswar, Bailly & Kroschel, section 4) computes alpha at the key frames
from the corpus visemes and fills "the remaining frames ... with cubic spline
interpolation". Each parameter is interpolated independently: on every interval
between knots :math:`x_i < x_{i+1}`

.. math:: s(t) = a_i + b_i (t - x_i) + c_i (t - x_i)^2 + d_i (t - x_i)^3,

with :math:`s(x_i) = y_i` and :math:`s, s', s''` continuous at the knots; the two
missing conditions are the end conditions (``bc_type``; the default
``"not-a-knot"`` is that of MATLAB's ``spline``, which the paper most likely used).
Before the first and after the last knot the value is held. The spline passes
exactly through every key frame but is not shape-preserving: between close knots
of different value it overshoots, i.e. leaves the range of the corpus visemes
(``pchip`` does not).

References
----------
de Boor, C. (1978). *A Practical Guide to Splines*. Springer.
"""

from __future__ import annotations

import numpy as np

from ..errors import UsageError
from .base import CoarticulationModel, keyframe_knots

BC_TYPES = ("not-a-knot", "natural", "clamped")


class SplineModel(CoarticulationModel):
    """Cubic spline through the key frames (one per parameter).

    Parameters
    ----------
    bc_type
        End conditions: ``"not-a-knot"`` (MATLAB's ``spline``), ``"natural"``
        (zero second derivative) or ``"clamped"`` (zero slope at the ends).
    """

    name = "spline"

    def __init__(self, bc_type: str = "not-a-knot") -> None:
        self.bc_type = bc_type
        self._validate()

    def _validate(self) -> None:
        if self.bc_type not in BC_TYPES:
            raise UsageError(f"spline bc_type must be one of {BC_TYPES}, not {self.bc_type!r}")

    def _trajectory(self, segments, targets, times):
        from scipy.interpolate import CubicSpline

        x, y = keyframe_knots(targets)
        if len(x) == 1:
            return np.repeat(y, len(times), axis=0)
        spline = CubicSpline(x, y, axis=0, bc_type=self.bc_type, extrapolate=False)
        return spline(np.clip(times, x[0], x[-1]))
