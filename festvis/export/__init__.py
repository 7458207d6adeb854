"""Exports into the tools people already use: animated glTF, the offline web player, ARKit curves.

``gltf``      the glTF 2.0 document of the morphed head (one morph target per channel)
``animated``  an utterance's head as ``.glb``/``.gltf`` with its sound beside it
"""

from .animated import ExportResult, write_animated_head
from .gltf import HeadMesh, Track, build_gltf, head_mesh

__all__ = ["ExportResult", "HeadMesh", "Track", "build_gltf", "head_mesh", "write_animated_head"]
