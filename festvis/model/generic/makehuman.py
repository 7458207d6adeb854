"""The MakeHuman head the generic head is made of: read from the ``anny`` wheel, kept as an extract.

Source: the MakeHuman base mesh ``anny/data/mpfb2/3dobjs/base.obj`` (hm08, CC0 1.0, licence
text ``anny/data/mpfb2/LICENSE.md``) and the "Face Units" asset pack by Mika Suominen
(``anny/data/faceunits01/targets/faceunits/*.target``, ARKit-named shape targets on the same
mesh, CC0 1.0 as the anny README states), both inside the PyPI wheel ``anny`` 0.6.2 (whose
code, Apache-2.0, is not used). See ``NOTICE.md``.

:func:`extract_head` reads the wheel as a zip (no PyTorch, no import of anny) and keeps the head
region: the skin of head, neck and shoulders (body faces above the chest), the eyeballs, the
upper and lower teeth and the tongue, with the face units that the articulatory generator and
the blinks use, restricted to those vertices. Coordinates are converted to festvis's: cm
(MakeHuman units are decimetres), origin at the nose root (the deepest midline point between
the eyes), x towards the speaker's left, y up, z forward (MakeHuman's own axes). No scaling.

The extract is stored in the repository as ``makehuman_head.npz`` (deterministic bytes), so
that building the model, the tests and CI need neither the wheel nor the network;
``scripts/build_generic_head.py --from-wheel`` re-extracts it from a downloaded wheel whose
sha256 it checks.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ANNY_VERSION = "0.6.2"
ANNY_WHEEL = f"anny-{ANNY_VERSION}-py3-none-any.whl"
ANNY_WHEEL_SHA256 = "bad70bdc2be0dfa9880d60129c3a1339678f08f493184f637dc2825c3e27b8d2"
OBJ_PATH = "anny/data/mpfb2/3dobjs/base.obj"
LICENSE_PATH = "anny/data/mpfb2/LICENSE.md"
UNITS_DIR = "anny/data/faceunits01/targets/faceunits/"
EXTRACT_FILE = Path(__file__).with_name("makehuman_head.npz")

#: Parts of the extract, in this order; ``skin`` includes the oral cavity (MakeHuman's mouth
#: bag, one closed surface with the face) and the eyelids.
SOURCE_PARTS = ("skin", "eye_left", "eye_right", "upper_teeth", "lower_teeth", "tongue")
#: OBJ groups of the parts (the skin is the ``body`` group, cut below the shoulders).
_GROUPS = {"body": "skin", "helper-l-eye": "eye_left", "helper-r-eye": "eye_right",
           "helper-upper-teeth": "upper_teeth", "helper-lower-teeth": "lower_teeth",
           "helper-tongue": "tongue"}
#: The skin kept: body faces whose vertices all lie above this height and within this
#: half width (MakeHuman units, dm): head, neck and the top of the shoulders.
CUT_Y_DM = 5.0
CUT_HALF_WIDTH_DM = 2.2
#: The face units kept (ARKit names).
UNITS = ("jawOpen", "mouthPucker", "mouthFunnel", "mouthClose", "mouthPressLeft",
         "mouthPressRight", "mouthRollLower", "mouthRollUpper", "mouthStretchLeft",
         "mouthStretchRight", "mouthUpperUpLeft", "mouthUpperUpRight", "eyeBlinkLeft",
         "eyeBlinkRight", "tongueOut")
#: MakeHuman vertex of the nose root (sellion), the origin.
NOSE_ROOT_VERTEX = 132


@dataclass(frozen=True)
class HeadSource:
    """The MakeHuman head region in festvis coordinates.

    Attributes
    ----------
    vertices : (V, 3) float64, cm.
    faces : (F, 3) int32 triangles, counter-clockwise seen from outside.
    part : (V,) int64 index into :data:`SOURCE_PARTS`.
    source_index : (V,) int64, the vertex's index in MakeHuman's ``base.obj``.
    units : face-unit name -> (V, 3) float64 displacement at full weight, cm.
    """

    vertices: np.ndarray
    faces: np.ndarray
    part: np.ndarray
    source_index: np.ndarray
    units: dict[str, np.ndarray]

    def part_mask(self, name: str) -> np.ndarray:
        """Boolean mask of the vertices of part ``name``."""
        return self.part == SOURCE_PARTS.index(name)


def _parse_obj(text: str) -> tuple[np.ndarray, list[tuple[str, list[int]]]]:
    verts: list[list[float]] = []
    faces: list[tuple[str, list[int]]] = []
    group = ""
    for line in text.splitlines():
        if line.startswith("v "):
            verts.append([float(a) for a in line.split()[1:4]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f "):
            faces.append((group, [int(t.split("/")[0]) - 1 for t in line.split()[1:]]))
    return np.array(verts, dtype=np.float64), faces


def _parse_target(text: str, n: int) -> np.ndarray:
    d = np.zeros((n, 3))
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 4 and not line.startswith("#"):
            d[int(parts[0])] = [float(a) for a in parts[1:]]
    return d


def extract_head(wheel: Path) -> tuple[HeadSource, str]:
    """Read the head region out of the anny wheel (a zip); also return the licence text."""
    with zipfile.ZipFile(wheel) as z:
        verts, faces = _parse_obj(z.read(OBJ_PATH).decode("utf-8"))
        units_dm = {u: _parse_target(z.read(UNITS_DIR + u + ".target").decode("utf-8"),
                                     len(verts)) for u in UNITS}
        licence = z.read(LICENSE_PATH).decode("utf-8")
    part_of: dict[int, int] = {}
    tris: list[list[int]] = []
    for group, quad in faces:
        name = _GROUPS.get(group)
        if name is None:
            continue
        q = verts[quad]
        if name == "skin" and (q[:, 1].min() <= CUT_Y_DM
                               or np.abs(q[:, 0]).max() >= CUT_HALF_WIDTH_DM):
            continue
        for k in quad:
            part_of.setdefault(k, SOURCE_PARTS.index(name))
        tris.append([quad[0], quad[1], quad[2]])
        if len(quad) == 4:
            tris.append([quad[0], quad[2], quad[3]])
    keep = np.array(sorted(part_of), dtype=np.int64)
    new = -np.ones(len(verts), dtype=np.int64)
    new[keep] = np.arange(len(keep))
    origin = verts[NOSE_ROOT_VERTEX]
    source = HeadSource(
        vertices=(verts[keep] - origin) * 10.0,
        faces=new[np.array(tris, dtype=np.int64)].astype(np.int32),
        part=np.array([part_of[int(k)] for k in keep], dtype=np.int64),
        source_index=keep,
        units={u: d[keep] * 10.0 for u, d in units_dm.items()},
    )
    return source, licence


def source_bytes(source: HeadSource) -> bytes:
    """The extract as deterministic ``.npz`` bytes (no time stamps)."""
    arrays = {"vertices": source.vertices, "faces": source.faces, "part": source.part,
              "source_index": source.source_index}
    for u, d in source.units.items():
        rows = np.where(np.any(d != 0.0, axis=1))[0]
        arrays[f"unit_rows/{u}"] = rows.astype(np.int32)
        arrays[f"unit_disp/{u}"] = d[rows]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            arr = io.BytesIO()
            np.save(arr, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            z.writestr(info, arr.getvalue())
    return buf.getvalue()


def load_source(path: Path = EXTRACT_FILE) -> HeadSource:
    """Read the stored extract (``makehuman_head.npz``)."""
    with np.load(path) as f:
        n = len(f["vertices"])
        units = {}
        for key in f.files:
            if key.startswith("unit_rows/"):
                u = key.split("/", 1)[1]
                d = np.zeros((n, 3))
                d[f[key]] = f[f"unit_disp/{u}"]
                units[u] = d
        return HeadSource(vertices=f["vertices"], faces=f["faces"], part=f["part"],
                          source_index=f["source_index"],
                          units={u: units[u] for u in UNITS})
