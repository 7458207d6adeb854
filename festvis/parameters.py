"""The six articulatory parameters of the paper's head model, in extraction order.

Guided PCA (paper section 2.2) extracts them in this order: ``jaw1``, ``lips1``,
``lips2``, ``lips3``, ``jaw2``, ``lar1``. Every array of parameters in festvis
(``alpha``, shape ``(..., 6)``) has its last axis in this order.
"""

PARAMS: tuple[str, ...] = ("jaw1", "lips1", "lips2", "lips3", "jaw2", "lar1")
