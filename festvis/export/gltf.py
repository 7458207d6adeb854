"""The animated head as glTF 2.0: one morph target per articulatory channel, weights keyframed.

festvis's head is linear in its parameters: the render vertices are

    v(alpha) = render_mean + sum_i alpha_i * render_basis[i]         (cm),

which is exactly a glTF morphed mesh: the base ``POSITION`` is ``render_mean``, morph target
``i`` displaces it by ``render_basis[i]``, and the morph *weights* are the parameters alpha.
A keyframed animation of the weights (one key per video frame, linear interpolation) then
reproduces festvis's own geometry at every frame up to float32 rounding (about 1e-6 mm);
viewers interpolate linearly between frames, exactly what the linear model does.

Units and axes: glTF is in metres with +Y up and the asset facing +Z, +X to its left;
festvis is in cm with the same axes, so positions are scaled by 0.01 and nothing is
rotated. Weights are unbounded floats in glTF (alpha of the corpus visemes lies roughly in
-2.5 .. 4); they are written as they are.

The JSON and the binary buffer are written here directly (not through trimesh, whose glTF
exporter writes neither morph targets nor animations, nor pygltflib, which would only wrap
the same dictionaries): glTF 2.0 is a small, fully specified format and the Khronos
validator checks what this module writes (see ``tests/test_export_gltf.py``).

Several coarticulation models can share one file: one animation per model, named after
it, on the same mesh (the web player shows them side by side).
"""

from __future__ import annotations

import io
import json
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: festvis's model units (cm) in glTF's (m).
METRES_PER_CM = 0.01

# glTF enums
_FLOAT, _USHORT, _UINT = 5126, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_LINEAR, _LINEAR_MIPMAP_LINEAR, _CLAMP = 9729, 9987, 33071


@dataclass(frozen=True)
class Track:
    """One animation of the morph weights: a coarticulation model's curves.

    Attributes
    ----------
    name
        The animation's name (the coarticulation model, e.g. ``"cohen-massaro"``).
    times
        Key times in seconds, strictly increasing, shape ``(T,)``.
    weights
        The weights (articulatory parameters) at those times, shape ``(T, C)``.
    """

    name: str
    times: np.ndarray
    weights: np.ndarray


@dataclass(frozen=True)
class HeadMesh:
    """What the exported mesh is made of (all in festvis units).

    Attributes
    ----------
    base
        Rest vertices ``render_mean``, (V, 3) cm.
    targets
        Displacements per unit weight ``render_basis``, (C, V, 3) cm.
    channels
        Name of each target (the articulatory parameters), length C.
    faces
        (F, 3) triangles, counter-clockwise seen from outside.
    uv
        (V, 2) texture coordinates with v = 0 at the bottom of the image (festvis's).
    texture
        (H, W, 3) uint8 sRGB image, row 0 at the top, or ``None``.
    """

    base: np.ndarray
    targets: np.ndarray
    channels: tuple[str, ...]
    faces: np.ndarray
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None
    name: str = "festvis head"
    extras: dict[str, Any] = field(default_factory=dict)


def head_mesh(model) -> HeadMesh:
    """The :class:`HeadMesh` of an :class:`~festvis.model.ArticulatoryModel`.

    One morph target per articulatory channel of the model: the six parameters
    (``model.PARAMS``), then, for a model with a tongue rig, the four tongue channels
    (:data:`festvis.tongue.CHANNELS`, weights in mm).
    """
    basis = np.asarray(getattr(model, "channel_basis", model.render_basis), dtype=np.float64)
    rig = getattr(model, "tongue_rig", None)
    names = tuple(model.PARAMS) + (tuple(rig.channels) if rig is not None else ())
    channels = names[: basis.shape[0]]
    return HeadMesh(base=np.asarray(model.render_mean, dtype=np.float64), targets=basis,
                    channels=channels, faces=np.asarray(model.faces),
                    uv=np.asarray(model.uv), texture=np.asarray(model.texture),
                    name=str(model.metadata.get("name", "festvis head")),
                    extras={"synthetic": bool(model.metadata.get("synthetic", False)),
                            "source": str(model.metadata.get("source", ""))})


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals (V, 3) float32; +Z for a vertex in no triangle.

    glTF requires every ``NORMAL`` to be of unit length, so lone vertices get a unit
    placeholder instead of zero.
    """
    from ..render.scene import VertexNormals

    n = VertexNormals(faces, len(vertices))(vertices).astype(np.float64)
    length = np.linalg.norm(n, axis=1)
    n[length < 0.5] = (0.0, 0.0, 1.0)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n.astype(np.float32)


class _Buffer:
    """The binary buffer being assembled, with its buffer views and accessors."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def view(self, blob: bytes, target: int | None = None) -> int:
        while len(self.data) % 4:
            self.data.append(0)
        entry: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.data),
                                 "byteLength": len(blob)}
        if target is not None:
            entry["target"] = target
        self.data.extend(blob)
        self.views.append(entry)
        return len(self.views) - 1

    def accessor(self, array: np.ndarray, kind: str, *, target: int | None = None,
                 bounds: bool = True) -> int:
        arr = np.ascontiguousarray(array)
        ctype = {np.dtype(np.float32): _FLOAT, np.dtype(np.uint16): _USHORT,
                 np.dtype(np.uint32): _UINT}[arr.dtype]
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[kind]
        flat = arr.reshape(-1, width)
        entry: dict[str, Any] = {"bufferView": self.view(arr.tobytes(), target),
                                 "componentType": ctype, "count": int(flat.shape[0]),
                                 "type": kind}
        if bounds:
            cast = float if ctype == _FLOAT else int
            entry["min"] = [cast(x) for x in flat.min(axis=0)]
            entry["max"] = [cast(x) for x in flat.max(axis=0)]
        self.accessors.append(entry)
        return len(self.accessors) - 1


def _png(texture: np.ndarray) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(texture[:, :, :3], dtype=np.uint8)).save(
        out, format="PNG", optimize=False, compress_level=6)
    return out.getvalue()


def _add_texture(doc: dict[str, Any], material: dict[str, Any], buf: _Buffer,
                 texture: np.ndarray) -> None:
    """Put ``texture`` into ``buf`` as a PNG and make it ``material``'s base colour.

    Adds the document's ``images``, ``samplers`` (linear, mipmapped, clamped) and
    ``textures``.
    """
    image = buf.view(_png(texture))
    doc["images"] = [{"bufferView": image, "mimeType": "image/png", "name": "texture"}]
    doc["samplers"] = [{"magFilter": _LINEAR, "minFilter": _LINEAR_MIPMAP_LINEAR,
                        "wrapS": _CLAMP, "wrapT": _CLAMP}]
    doc["textures"] = [{"sampler": 0, "source": 0}]
    material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0, "texCoord": 0}


def _animation(buf: _Buffer, track: Track, n_targets: int) -> dict[str, Any]:
    """One track as a glTF animation of the head node's morph weights (linear keys).

    Its key times (s) and weights go into ``buf``; a single key is held for 1 ms, since a
    one-key animation would not play.

    Raises
    ------
    ValueError
        If the weights are not (keys, ``n_targets``) or the key times do not increase.
    """
    times = np.asarray(track.times, dtype=np.float64)
    weights = np.asarray(track.weights, dtype=np.float64)
    if weights.shape != (len(times), n_targets):
        raise ValueError(f"track {track.name!r}: weights of shape {weights.shape}, "
                         f"expected {(len(times), n_targets)}")
    if len(times) and np.any(np.diff(times) <= 0):
        raise ValueError(f"track {track.name!r}: key times must increase")
    if len(times) == 1:  # a single key still animates: hold it for one frame
        times = np.array([times[0], times[0] + 1e-3])
        weights = np.vstack([weights, weights])
    sampler = {"input": buf.accessor(times.astype(np.float32), "SCALAR"),
               "output": buf.accessor(weights.astype(np.float32).reshape(-1), "SCALAR",
                                      bounds=False),
               "interpolation": "LINEAR"}
    return {"name": track.name, "samplers": [sampler],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}


def build_gltf(mesh: HeadMesh, tracks: Sequence[Track], *,
               extras: dict[str, Any] | None = None) -> tuple[dict[str, Any], bytes]:
    """Assemble the glTF document and its binary buffer.

    Parameters
    ----------
    mesh
        The head (:func:`head_mesh`).
    tracks
        The animations; each one's weights have one column per morph target.
    extras
        Put under the document's ``extras["festvis"]`` (timing, audio, provenance).

    Returns
    -------
    (dict, bytes)
        The JSON document (its single buffer has no ``uri`` yet) and the buffer bytes.
    """
    n_targets = len(mesh.channels)
    buf = _Buffer()
    base = (mesh.base * METRES_PER_CM).astype(np.float32)
    n_vertices = len(base)
    faces = np.asarray(mesh.faces)
    index_type = np.uint16 if n_vertices < 65535 else np.uint32
    attributes = {
        "POSITION": buf.accessor(base, "VEC3", target=_ARRAY_BUFFER),
        "NORMAL": buf.accessor(vertex_normals(base, faces), "VEC3", target=_ARRAY_BUFFER,
                               bounds=False),
    }
    primitive: dict[str, Any] = {"attributes": attributes, "mode": 4}
    doc: dict[str, Any] = {"asset": {"version": "2.0",
                                     "generator": _generator()}}
    if mesh.uv is not None:
        uv = np.asarray(mesh.uv, dtype=np.float64)
        # glTF puts (0, 0) at the top-left of the image; festvis's v = 0 is the bottom.
        st = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]).astype(np.float32)
        attributes["TEXCOORD_0"] = buf.accessor(st, "VEC2", target=_ARRAY_BUFFER, bounds=False)
    primitive["indices"] = buf.accessor(faces.astype(index_type).reshape(-1), "SCALAR",
                                        target=_ELEMENT_ARRAY_BUFFER)
    primitive["targets"] = [
        {"POSITION": buf.accessor((np.asarray(t) * METRES_PER_CM).astype(np.float32), "VEC3",
                                  target=_ARRAY_BUFFER)}
        for t in mesh.targets]
    material: dict[str, Any] = {"name": "skin", "doubleSided": False,
                                "pbrMetallicRoughness": {"metallicFactor": 0.0,
                                                         "roughnessFactor": 0.7}}
    if mesh.texture is not None and mesh.uv is not None:
        _add_texture(doc, material, buf, np.asarray(mesh.texture))
    primitive["material"] = 0
    doc["materials"] = [material]
    doc["meshes"] = [{"name": mesh.name, "primitives": [primitive],
                      "weights": [0.0] * n_targets,
                      "extras": {"targetNames": list(mesh.channels), **mesh.extras}}]
    doc["nodes"] = [{"name": "head", "mesh": 0}]
    doc["scenes"] = [{"name": "festvis", "nodes": [0]}]
    doc["scene"] = 0
    animations = [_animation(buf, track, n_targets) for track in tracks]
    if animations:
        doc["animations"] = animations
    while len(buf.data) % 4:
        buf.data.append(0)
    doc["buffers"] = [{"byteLength": len(buf.data)}]
    doc["bufferViews"] = buf.views
    doc["accessors"] = buf.accessors
    if extras:
        doc["extras"] = {"festvis": extras}
    return doc, bytes(buf.data)


def _generator() -> str:
    from .. import __version__

    return f"festvis {__version__}"


def glb_bytes(doc: dict[str, Any], binary: bytes) -> bytes:
    """Pack a document and its buffer as a binary glTF (GLB) container."""
    text = json.dumps(doc, separators=(",", ":"), sort_keys=False).encode("utf-8")
    text += b" " * (-len(text) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return b"".join([struct.pack("<4sII", b"glTF", 2, total),
                     struct.pack("<I4s", len(text), b"JSON"), text,
                     struct.pack("<I4s", len(binary), b"BIN\0"), binary])


def read_glb(data: bytes) -> tuple[dict[str, Any], bytes]:
    """Unpack a GLB container into its JSON document and binary chunk."""
    magic, version, total = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF" or version != 2 or total != len(data):
        raise ValueError("not a glTF 2.0 binary file")
    length, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON":
        raise ValueError("a GLB's first chunk must be its JSON")
    doc = json.loads(data[20:20 + length].decode("utf-8"))
    pos = 20 + length
    binary = b""
    if pos < len(data):
        blen, bkind = struct.unpack_from("<I4s", data, pos)
        if bkind != b"BIN\0":
            raise ValueError("a GLB's second chunk must be its binary buffer")
        binary = data[pos + 8:pos + 8 + blen]
    return doc, binary


def accessor_array(doc: dict[str, Any], binary: bytes, index: int) -> np.ndarray:
    """The data of accessor ``index`` as an array of shape (count, width) or (count,)."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {_FLOAT: np.float32, _USHORT: np.uint16, _UINT: np.uint32}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    arr = np.frombuffer(binary, dtype=dtype, count=acc["count"] * width, offset=start)
    return arr if width == 1 else arr.reshape(acc["count"], width)
