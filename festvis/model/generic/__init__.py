"""The bundled generic head: synthetic, made by a procedural geometry and an articulatory generator.

Modules: :mod:`surface` (the neutral head surface), :mod:`points` (the 283 model points),
:mod:`articulation` (the articulatory generator: gestures -> displaced points),
:mod:`synthetic` (per-viseme targets from ``viseme_targets.toml`` -> the corpus), :mod:`groups`
(point groups and landmarks), :mod:`mesh` (the render mesh: skin, inner lips, oral cavity, teeth,
tongue), :mod:`texture` (the procedural texture) and :mod:`head` (assembling the model).
``scripts/build_generic_head.py`` writes ``festvis/assets/generic_head.npz`` from these.
"""
