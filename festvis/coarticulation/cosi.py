"""``cosi``: Cohen-Massaro with temporal shift and resistance (after Cosi et al. 2002).

Cosi, Magno Caldognetto, Perin and Zmarich modified the dominance model of
Cohen and Massaro (see :mod:`festvis.coarticulation.cohen_massaro`) for the
Italian talking head LUCIA with two additions, both per phone class and
per articulatory parameter:

- a *temporal shift* :math:`\\Delta_{sp}` (s) of each dominance function
  against its key frame, so that a gesture may start (or peak) earlier than
  the acoustic segment, as the lip rounding of rounded vowels does:
  :math:`\\tau` is measured from :math:`[t_s + \\Delta_{sp}, e_s + \\Delta_{sp}]`;
- a *resistance* :math:`\\rho_{sp} \\in [0, 1)`: around its own key frame a
  resistant target suppresses the dominance of every other target,

  .. math:: R_{sp}(t) = \\rho_{sp}\\, \\frac{\\tilde D_{sp}(t)}{a_{sp}}, \\qquad
     D'_{sp}(t) = \\tilde D_{sp}(t) \\prod_{r \\ne s} \\bigl(1 - R_{rp}(t)\\bigr),

  so that a bilabial closes the lips even between open vowels without the
  huge magnitude the plain model needs, and a target that does not resist
  lets itself be coarticulated.

The trajectory is :math:`F_p(t) = \\sum_s D'_{sp} T_{sp} / \\sum_s D'_{sp}` (plus
the small continuous background of the plain model, which also defines it far
from every target): a convex combination of the targets, continuous, with each
target's window cut where negligible so the cost is linear in the length.
Coefficients: ``viseme_maps/coarticulation/cosi.toml``.

References
----------
Cosi, P., Magno Caldognetto, E., Perin, G. and Zmarich, C. (2002). Labial
coarticulation modeling for realistic facial animation. In *Proceedings of the
4th IEEE International Conference on Multimodal Interfaces (ICMI 2002)*,
pp. 505-510.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .cohen_massaro import BOUNDS, KEYS, CohenMassaroModel

COSI_KEYS = (*KEYS, "shift", "resistance")
COSI_BOUNDS = {**BOUNDS, "shift": (-0.2, 0.2), "resistance": (0.0, 0.99)}


class CosiModel(CohenMassaroModel):
    """Modified Cohen-Massaro model with temporal shift and resistance.

    Parameters
    ----------
    params
        Coefficient table: a name in ``viseme_maps/coarticulation/`` (default
        ``"cosi"``), a TOML path, or a dict ``{"classes": ..., "coproduction": ...}``
        with ``a, theta_anticipatory, theta_carryover, c, shift, resistance``.
    cutoff
        :math:`L`: dominance tails are cut below :math:`e^{-L}`.
    """

    name = "cosi"
    section = "coproduction"
    keys = COSI_KEYS
    bounds = COSI_BOUNDS

    def __init__(self, params: str | Path | dict[str, Any] = "cosi",
                 cutoff: float = 8.0) -> None:
        super().__init__(params=params, cutoff=cutoff)
