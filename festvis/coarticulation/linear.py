"""``linear``: straight lines between the key frames (baseline).

For :math:`x_i \\le t \\le x_{i+1}`

.. math:: \\alpha(t) = y_i + \\frac{t - x_i}{x_{i+1} - x_i} (y_{i+1} - y_i),

held constant before the first and after the last key frame. Continuous, within
the range of the targets, with kinks at every key frame: the simplest model that
reaches every target, and a floor for comparing the others.
"""

from __future__ import annotations

import numpy as np

from .base import CoarticulationModel, keyframe_knots


class LinearModel(CoarticulationModel):
    """Piecewise-linear interpolation between key frames (no settings)."""

    name = "linear"

    def __init__(self) -> None:
        pass

    def _trajectory(self, segments, targets, times):
        x, y = keyframe_knots(targets)
        return np.column_stack([np.interp(times, x, y[:, p]) for p in range(y.shape[1])])
