"""The bundled generic head: MakeHuman geometry (CC0) moved by a synthetic articulatory generator.

Modules: :mod:`makehuman` (the head region and face units read from the anny wheel, kept as
``makehuman_head.npz``), :mod:`anatomy` (condyles, jaw weights, lip contact line, oral
cavity), :mod:`points` (the 283 model points), :mod:`articulation` (the articulatory
generator: gestures -> displaced vertices), :mod:`synthetic` (per-viseme targets from
``viseme_targets.toml`` -> the corpus), :mod:`groups` (point groups and landmarks),
:mod:`mesh` (the render mesh and its parts), :mod:`texture` (the palette colours) and
:mod:`head` (assembling the model). ``scripts/build_generic_head.py`` writes
``festvis/assets/generic_head.npz`` from these.
"""
