"""The festvis model file: a versioned ``.npz`` archive, written with deterministic bytes.

Layout (format ``festvis-model``, version 1). Every member is a plain NumPy array, so the file
loads without pickle:

==================  ==================  ===================================================
key                 shape / dtype       meaning
==================  ==================  ===================================================
format              () str              ``"festvis-model"``
format_version      () int64            1
params              (6,) str            parameter names, ``jaw1 lips1 lips2 lips3 jaw2 lar1``
mean                (P, 3) float64      mean shape ``p_mean``, cm
basis               (6, P, 3) float64   predictors ``m_1..m_6`` (columns of ``M``), cm
viseme_labels       (N,) str            corpus viseme labels
viseme_alpha        (N, 6) float64      parameters of each corpus viseme
point_names         (P,) str            point names
group_names         (G,) str            point-group names
group_offsets       (G+1,) int64        group g is ``group_members[off[g]:off[g+1]]``
group_members       (sum,) int64        point indices
landmark_names      (L,) str            landmark names (measures use them)
landmark_index      (L,) int64          their point indices
guides              (6,) str            guide group of each parameter
faces               (F, 3) int32        render triangles (indices of render vertices)
uv                  (V, 2) float64      texture coordinates, 0..1, v up
texture             (H, W, 3) uint8     texture image, row 0 at the top
bind_indices        (V, K) int32        points each render vertex follows
bind_weights        (V, K) float64      their weights (rows sum to 1)
bind_offsets        (V, 3) float64      fixed offsets, cm
variance_explained  (6,) float64        variance fraction per parameter
rms_error_mm        (N,) float64        reconstruction error per viseme, mm
metadata            () str              JSON: source, synthetic, units, festvis_version...
==================  ==================  ===================================================

Optional, all five or none (the tongue rig, :mod:`festvis.model.tongue_rig`; a file without
them renders a neutral tongue, which follows the jaw only):

==================  ==================  ===================================================
tongue_channels     (C,) str            channel names (:data:`festvis.tongue.CHANNELS`)
tongue_vertices     (Vt,) int64         render vertices of the tongue
tongue_basis        (C, Vt, 3) float64  their displacement per mm of each channel, cm
tongue_reference    (2,) int64          index into tongue_vertices of the tip and dorsum
tongue_limits       (5,) float64        where the mouth stops them, cm (``LIMITS``)
==================  ==================  ===================================================

Optional (a file without it lets every render vertex follow the points' motion):

==================  ==================  ===================================================
fixed_vertices      (V,) bool           render vertices no parameter moves (the skull's,
                                        the shoulders': :attr:`ArticulatoryModel.fixed_vertices`)
==================  ==================  ===================================================
"""

from __future__ import annotations

import io
import json
import os
import tokenize
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import FestvisError, ModelError, UsageError
from ..fileio import atomic_path, check_input_file, size_limit
from .articulatory import ArticulatoryModel
from .guided_pca import PARAMS
from .render_binding import RenderBinding
from .tongue_rig import LIMITS, TongueRig

FORMAT = "festvis-model"
FORMAT_VERSION = 1
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
#: Members stored uncompressed: the big arrays, whose inflation would dominate the load time
#: (the binding's floats barely compress anyway).
_STORED = frozenset({"texture", "bind_weights", "bind_offsets"})

_REQUIRED = (
    "format", "format_version", "params", "mean", "basis", "viseme_labels", "viseme_alpha",
    "point_names", "group_names", "group_offsets", "group_members", "landmark_names",
    "landmark_index", "guides", "faces", "uv", "texture", "bind_indices", "bind_weights",
    "bind_offsets", "variance_explained", "rms_error_mm", "metadata",
)
#: Members that must hold numbers (not strings).
_NUMERIC = ("mean", "basis", "viseme_alpha", "group_offsets", "group_members",
            "landmark_index", "faces", "uv", "texture", "bind_indices", "bind_weights",
            "bind_offsets", "variance_explained", "rms_error_mm")
#: The optional tongue rig's members (all or none).
_TONGUE = ("tongue_channels", "tongue_vertices", "tongue_basis", "tongue_reference",
           "tongue_limits")


def model_to_arrays(model: ArticulatoryModel) -> dict[str, np.ndarray]:
    """The arrays that represent ``model`` in a model file (see the module docstring)."""
    group_names = sorted(model.groups)
    members = [np.asarray(model.groups[g], dtype=np.int64) for g in group_names]
    offsets = np.cumsum([0] + [len(m) for m in members]).astype(np.int64)
    lm_names = sorted(model.landmarks)
    meta = dict(model.metadata)
    meta.pop("path", None)
    meta.setdefault("units", "cm")
    meta["format_version"] = FORMAT_VERSION
    fixed = {} if model.fixed_vertices is None else {
        "fixed_vertices": np.ascontiguousarray(model.fixed_vertices, dtype=bool)}
    return _core_arrays(model, group_names, members, offsets, lm_names, meta) | \
        _tongue_arrays(model.tongue_rig) | fixed


def _tongue_arrays(rig: TongueRig | None) -> dict[str, np.ndarray]:
    if rig is None:
        return {}
    return {
        "tongue_channels": np.array(rig.channels, dtype=str),
        "tongue_vertices": np.ascontiguousarray(rig.vertices, dtype=np.int64),
        "tongue_basis": np.ascontiguousarray(rig.basis, dtype=np.float64),
        "tongue_reference": np.ascontiguousarray(rig.reference, dtype=np.int64),
        "tongue_limits": np.ascontiguousarray(rig.limits, dtype=np.float64),
    }


def _core_arrays(model: ArticulatoryModel, group_names: list[str], members: list[np.ndarray],
                 offsets: np.ndarray, lm_names: list[str], meta: dict[str, Any]
                 ) -> dict[str, np.ndarray]:
    return {
        "format": np.array(FORMAT),
        "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
        "params": np.array(PARAMS),
        "mean": np.ascontiguousarray(model.mean, dtype=np.float64),
        "basis": np.ascontiguousarray(model.basis, dtype=np.float64),
        "viseme_labels": np.array(model.viseme_labels, dtype=str),
        "viseme_alpha": np.ascontiguousarray(model.viseme_alpha, dtype=np.float64),
        "point_names": np.array(model.point_names, dtype=str),
        "group_names": np.array(group_names, dtype=str),
        "group_offsets": offsets,
        "group_members": (np.concatenate(members) if members else np.zeros(0)).astype(np.int64),
        "landmark_names": np.array(lm_names, dtype=str),
        "landmark_index": np.array([model.landmarks[n] for n in lm_names], dtype=np.int64),
        "guides": np.array([model.guides[p] for p in PARAMS], dtype=str),
        "faces": np.ascontiguousarray(model.faces, dtype=np.int32),
        "uv": np.ascontiguousarray(model.uv, dtype=np.float64),
        "texture": np.ascontiguousarray(model.texture, dtype=np.uint8),
        "bind_indices": np.ascontiguousarray(model.binding.indices, dtype=np.int32),
        "bind_weights": np.ascontiguousarray(model.binding.weights, dtype=np.float64),
        "bind_offsets": np.ascontiguousarray(model.binding.offsets, dtype=np.float64),
        "variance_explained": np.asarray(model.variance_explained, dtype=np.float64),
        "rms_error_mm": np.asarray(model.rms_error_mm, dtype=np.float64),
        "metadata": np.array(json.dumps(meta, sort_keys=True, ensure_ascii=False)),
    }


def model_bytes(model: ArticulatoryModel) -> bytes:
    """The model file's bytes: a zip of ``.npy`` members with fixed names, order and dates."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, arr in model_to_arrays(model).items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_STORED if key in _STORED else zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, member.getvalue(), compress_type=info.compress_type,
                        compresslevel=None if key in _STORED else 6)
    return buf.getvalue()


def check_model_path(path: str | os.PathLike[str]) -> Path:
    """Return ``path`` if it names a model file to write (``.npz``), else raise UsageError.

    Commands call it before their work, so that a wrong name fails at once.
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise UsageError(f"{path}: a model file is written as .npz (a NumPy archive)")
    return path


def save_model(model: ArticulatoryModel, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` to ``path`` atomically (same model, same bytes).

    Raises
    ------
    UsageError
        If ``path`` does not end in ``.npz``.
    """
    path = check_model_path(path)
    arrays = model_to_arrays(model)
    try:
        model_from_arrays({k: np.asarray(v) for k, v in arrays.items()}, path)
    except ModelError as exc:  # the check that loading makes: never write what cannot load
        raise ModelError(f"not written: the model is invalid ({exc.message})",
                         file=path) from None
    data = model_bytes(model)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def _fail(path: Path, msg: str) -> ModelError:
    return ModelError(msg, file=path)


def _names(arrays: dict[str, np.ndarray], key: str, path: Path) -> np.ndarray:
    """Member ``key``, which must be a 1-D array of strings (checked before it is read:
    ``str()`` of each row of a large 2-D array would take minutes)."""
    arr = np.asarray(arrays[key])
    if arr.ndim != 1 or (arr.size and arr.dtype.kind not in "US"):
        raise _fail(path, f"{key} must be a list of names, got {arr.dtype} {arr.shape}")
    return arr


def _as_str(arr: np.ndarray) -> str:
    return str(arr[()])


def load_model_file(path: str | os.PathLike[str]) -> ArticulatoryModel:
    """Read and validate a model file.

    Raises
    ------
    ModelError
        Naming the file, if it is missing, not a festvis model, of an unsupported version, or
        inconsistent (shapes, indices, non-finite values, weights...).
    """
    path = Path(path)
    if not path.exists():
        raise _fail(path, "no such model file")
    try:
        check_input_file(path, "model", "model file")
    except FestvisError as exc:
        raise _fail(path, exc.message) from None
    if not zipfile.is_zipfile(path):
        # np.load would try such a file as a pickle and speak of allow_pickle.
        raise _fail(path, "not a festvis model file (not an .npz archive)")
    arrays = read_npz(path, size_limit("model"))
    try:
        return model_from_arrays(arrays, path)
    except (TypeError, ValueError, IndexError, KeyError, OverflowError) as exc:
        raise _fail(path, f"malformed model file ({type(exc).__name__}: {exc})") from None


def read_npz(path: Path, limit: int) -> dict[str, np.ndarray]:
    """Read the ``.npy`` members of an ``.npz`` archive, checking sizes before allocating.

    Every member must be a ``.npy`` array without Python objects; the sizes declared by
    the zip directory and by each ``.npy`` header (shape x item size) are checked
    against ``limit`` bytes in all before any array is allocated, so neither a header
    claiming a (10^12, 3) array nor a deflate bomb is read. (``zipfile`` stops each
    member at its declared size and checks its CRC.)

    Raises
    ------
    ModelError
        If the archive or a member is malformed or too large.
    """
    arrays: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            declared = sum(i.file_size for i in infos)
            if declared > limit:
                raise _fail(path, f"its members decompress to {declared} bytes, more than the "
                                  f"{limit} festvis reads from a model file")
            for info in infos:
                if not info.filename.endswith(".npy") or info.is_dir():
                    raise _fail(path, f"member {info.filename!r} is not a .npy array")
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    if version == (1, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
                    elif version == (2, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
                    else:
                        raise ValueError(f"unsupported .npy version {version}")
                    if dtype.hasobject:
                        raise _fail(path, f"member {info.filename!r} holds Python objects")
                    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
                    if nbytes > info.file_size:
                        raise _fail(path, f"member {info.filename!r} declares {shape} "
                                          f"{dtype} ({nbytes} bytes) but holds only "
                                          f"{info.file_size} bytes")
                    count = int(np.prod(shape, dtype=object))
                    data = fh.read(nbytes)
                    if len(data) != nbytes:
                        raise ValueError(f"member {info.filename!r} is truncated")
                    arr = np.frombuffer(data, dtype=dtype, count=count) if count else \
                        np.zeros(0, dtype=dtype)
                    arr = arr.reshape(shape, order="F" if fortran else "C")
                    arrays[info.filename[:-4]] = arr.copy()
    except ModelError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, OSError, EOFError,
            NotImplementedError, TypeError, RuntimeError, SyntaxError,
            tokenize.TokenError) as exc:  # the last two: NumPy parsing a bad .npy header
        raise _fail(path, f"not a festvis model file (cannot read it as .npz: {exc})") from None
    return arrays


def _check_format(arrays: dict[str, np.ndarray], path: Path) -> None:
    """The format marker, its version, the required arrays and their kinds."""
    fmt = np.asarray(arrays.get("format", np.array(0)))
    if fmt.shape != () or fmt.dtype.kind not in "US" or _as_str(fmt) != FORMAT:
        raise _fail(path, f"not a festvis model file (no '{FORMAT}' format marker)")
    fv = np.asarray(arrays.get("format_version", np.array(-1)))
    if fv.shape != () or fv.dtype.kind not in "iu":
        raise _fail(path, f"format_version must be an integer, got {fv.dtype} {fv.shape}")
    version = int(fv[()])
    if version != FORMAT_VERSION:
        raise _fail(path, f"model format version {version} is not supported by festvis "
                          f"{__version__} (it reads version {FORMAT_VERSION}); rebuild the model")
    missing = [k for k in _REQUIRED if k not in arrays]
    if missing:
        raise _fail(path, f"model file lacks {', '.join(missing)}")
    params = tuple(str(s) for s in _names(arrays, "params", path))
    if params != PARAMS:
        raise _fail(path, f"parameters are {params}, expected {PARAMS}")
    for key in _NUMERIC:
        if np.asarray(arrays[key]).dtype.kind not in "iufb":
            raise _fail(path, f"{key} must be numbers, got {np.asarray(arrays[key]).dtype}")


def _check_shape_and_visemes(a: dict[str, np.ndarray], path: Path
                             ) -> tuple[int, tuple[str, ...], tuple[str, ...]]:
    """Mean and basis shapes, the viseme labels and parameters, the point names, and
    finiteness: the number of points, the labels and the names."""
    mean, basis = a["mean"], a["basis"]
    if mean.ndim != 2 or mean.shape[1] != 3 or mean.shape[0] < 1:
        raise _fail(path, f"mean must be (P, 3), got {mean.shape}")
    p = mean.shape[0]
    if basis.shape != (len(PARAMS), p, 3):
        raise _fail(path, f"basis must be ({len(PARAMS)}, {p}, 3), got {basis.shape}")
    labels = tuple(str(s) for s in _names(a, "viseme_labels", path))
    alpha = a["viseme_alpha"]
    if alpha.shape != (len(labels), len(PARAMS)):
        raise _fail(path, f"viseme_alpha must be ({len(labels)}, 6), got {alpha.shape}")
    if not labels:
        raise _fail(path, "the model has no visemes")
    if len(set(labels)) != len(labels):
        dup = sorted({x for x in labels if labels.count(x) > 1})
        raise _fail(path, f"duplicate viseme labels: {', '.join(dup)}")
    names = tuple(str(s) for s in _names(a, "point_names", path))
    if len(names) != p:
        raise _fail(path, f"{len(names)} point names for {p} points")
    for key in ("mean", "basis", "viseme_alpha", "uv", "bind_weights", "bind_offsets"):
        if not np.all(np.isfinite(a[key])):
            raise _fail(path, f"{key} has non-finite values")
    return p, labels, names


def _groups_and_landmarks(a: dict[str, np.ndarray], p: int, path: Path
                          ) -> tuple[dict[str, np.ndarray], dict[str, int], list[str]]:
    """The point groups, the landmarks (name -> point) and the six guide groups."""
    gnames = [str(s) for s in _names(a, "group_names", path)]
    goff, gmem = a["group_offsets"], a["group_members"]
    if goff.shape != (len(gnames) + 1,) or goff[0] != 0 or goff[-1] != len(gmem) or np.any(
            np.diff(goff) < 0):
        raise _fail(path, "group_offsets do not match group_names and group_members")
    if gmem.size and (gmem.min() < 0 or gmem.max() >= p):
        raise _fail(path, f"a point group refers to a point outside 0..{p - 1}")
    groups = {g: gmem[goff[i]:goff[i + 1]].astype(np.int64) for i, g in enumerate(gnames)}
    lnames = [str(s) for s in _names(a, "landmark_names", path)]
    lidx = a["landmark_index"]
    if lidx.shape != (len(lnames),) or (lidx.size and (lidx.min() < 0 or lidx.max() >= p)):
        raise _fail(path, "landmark_index does not match landmark_names or is out of range")
    guides = [str(s) for s in _names(a, "guides", path)]
    if len(guides) != len(PARAMS):
        raise _fail(path, f"guides must name {len(PARAMS)} groups")
    return groups, {n: int(i) for n, i in zip(lnames, lidx, strict=True)}, guides


def _render_binding(a: dict[str, np.ndarray], p: int, path: Path) -> RenderBinding:
    """The render mesh's binding to the points, and its faces, UVs and texture shapes."""
    bi, bw, bo = a["bind_indices"], a["bind_weights"], a["bind_offsets"]
    if bi.ndim != 2 or bw.shape != bi.shape or bo.shape != (bi.shape[0], 3):
        raise _fail(path, f"render binding shapes disagree: indices {bi.shape}, weights "
                          f"{bw.shape}, offsets {bo.shape}")
    v = bi.shape[0]
    if bi.size and (bi.min() < 0 or bi.max() >= p):
        raise _fail(path, f"render binding refers to a point outside 0..{p - 1}")
    if v and not np.allclose(bw.sum(axis=1), 1.0, atol=1e-6):
        raise _fail(path, "render binding weights of a vertex do not sum to 1")
    faces, uv, tex = a["faces"], a["uv"], a["texture"]
    if faces.ndim != 2 or faces.shape[1] != 3 or (faces.size and (faces.min() < 0
                                                                  or faces.max() >= v)):
        raise _fail(path, f"faces must be (F, 3) indices of the {v} render vertices")
    if uv.shape != (v, 2):
        raise _fail(path, f"uv must be ({v}, 2), got {uv.shape}")
    if tex.dtype != np.uint8 or tex.ndim != 3 or tex.shape[2] != 3 or tex.shape[0] < 1:
        raise _fail(path, f"texture must be an (H, W, 3) uint8 image, got {tex.shape} {tex.dtype}")
    return RenderBinding(indices=bi.astype(np.int32), weights=bw.astype(np.float64),
                         offsets=bo.astype(np.float64))


def _tongue_rig(a: dict[str, np.ndarray], n_vertices: int, path: Path) -> TongueRig | None:
    """The optional tongue rig (all of :data:`_TONGUE` or none of them)."""
    present = [k for k in _TONGUE if k in a]
    if not present:
        return None
    if len(present) != len(_TONGUE):
        missing = [k for k in _TONGUE if k not in a]
        raise _fail(path, f"the tongue rig lacks {', '.join(missing)}")
    from ..tongue import CHANNELS

    channels = tuple(str(s) for s in _names(a, "tongue_channels", path))
    if channels != CHANNELS:
        raise _fail(path, f"tongue channels are {channels}, expected {CHANNELS}")
    for key in _TONGUE[1:]:
        if np.asarray(a[key]).dtype.kind not in "iuf":
            raise _fail(path, f"{key} must be numbers, got {np.asarray(a[key]).dtype}")
    tv, tb = np.asarray(a["tongue_vertices"]), np.asarray(a["tongue_basis"])
    ref, lim = np.asarray(a["tongue_reference"]), np.asarray(a["tongue_limits"])
    if tv.ndim != 1 or tv.dtype.kind not in "iu" or (tv.size and (tv.min() < 0 or
                                                                  tv.max() >= n_vertices)):
        raise _fail(path, f"tongue_vertices must be indices of the {n_vertices} render vertices")
    if tb.shape != (len(channels), len(tv), 3) or not np.all(np.isfinite(tb)):
        raise _fail(path, f"tongue_basis must be finite ({len(channels)}, {len(tv)}, 3), "
                          f"got {tb.shape}")
    if ref.shape != (2,) or ref.dtype.kind not in "iu" or ref.min() < 0 or ref.max() >= len(tv):
        raise _fail(path, "tongue_reference must be two indices into tongue_vertices")
    if lim.shape != (len(LIMITS),) or not np.all(np.isfinite(lim)):
        raise _fail(path, f"tongue_limits must be {len(LIMITS)} finite numbers (cm)")
    return TongueRig(channels=channels, vertices=tv.astype(np.int64),
                     basis=tb.astype(np.float64), reference=ref.astype(np.int64),
                     limits=lim.astype(np.float64))


def _fixed_vertices(a: dict[str, np.ndarray], n_vertices: int, path: Path) -> np.ndarray | None:
    """The optional mask of the render vertices that no parameter moves."""
    if "fixed_vertices" not in a:
        return None
    fixed = np.asarray(a["fixed_vertices"])
    if fixed.dtype != bool or fixed.shape != (n_vertices,):
        raise _fail(path, f"fixed_vertices must be ({n_vertices},) bool, got {fixed.shape} "
                          f"{fixed.dtype}")
    return fixed.copy()


def _metadata(a: dict[str, np.ndarray], n_labels: int, path: Path) -> dict[str, Any]:
    """The quality figures' lengths, and the metadata JSON object (with ``path`` added)."""
    ve, rms = a["variance_explained"], a["rms_error_mm"]
    if ve.shape != (len(PARAMS),) or rms.shape != (n_labels,):
        raise _fail(path, "variance_explained / rms_error_mm have the wrong length")
    md = np.asarray(a["metadata"])
    if md.shape != () or md.dtype.kind not in "US":
        raise _fail(path, f"metadata must be a JSON text, got {md.dtype} {md.shape}")
    try:
        meta: dict[str, Any] = json.loads(_as_str(md))
    except json.JSONDecodeError as exc:
        raise _fail(path, f"metadata is not valid JSON: {exc.msg}") from None
    except RecursionError:
        raise _fail(path, "metadata is not valid JSON: nested too deeply") from None
    if not isinstance(meta, dict):
        raise _fail(path, "metadata must be a JSON object")
    meta["path"] = str(path)
    return meta


def model_from_arrays(arrays: dict[str, np.ndarray], path: Path) -> ArticulatoryModel:
    """Validate the arrays of a model file and build the model (see :func:`load_model_file`).

    The checks run in the file's order: format, shapes and visemes, groups and
    landmarks, the render binding, then the metadata.
    """
    _check_format(arrays, path)
    a = arrays
    _, labels, names = _check_shape_and_visemes(a, path)
    groups, landmarks, guides = _groups_and_landmarks(a, a["mean"].shape[0], path)
    binding = _render_binding(a, a["mean"].shape[0], path)
    rig = _tongue_rig(a, binding.n_vertices, path)
    fixed = _fixed_vertices(a, binding.n_vertices, path)
    meta = _metadata(a, len(labels), path)
    return ArticulatoryModel(
        mean=a["mean"].astype(np.float64), basis=a["basis"].astype(np.float64),
        viseme_labels=labels, viseme_alpha=a["viseme_alpha"].astype(np.float64),
        point_names=names, groups=groups, landmarks=landmarks,
        guides=dict(zip(PARAMS, guides, strict=True)), faces=a["faces"].astype(np.int32),
        uv=a["uv"].astype(np.float64), texture=a["texture"], binding=binding,
        variance_explained=a["variance_explained"].astype(np.float64),
        rms_error_mm=a["rms_error_mm"].astype(np.float64), metadata=meta, tongue_rig=rig,
        fixed_vertices=fixed,
    )
