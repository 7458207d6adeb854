"""The text import format of viseme corpora, and its reader and writer.

A corpus is a directory (or the path of its ``corpus.toml``) holding:

``corpus.toml``
    ::

        format = "festvis-corpus"
        version = 1
        name = "speaker A"
        source = "where the data come from"   # free text, kept in the model's metadata
        synthetic = false                     # true only for generated data
        units = "cm"                          # "cm" or "mm"; coordinates are converted to cm
        points = "points.csv"                 # the default file names
        visemes = "visemes.csv"
        triangles = "triangles.csv"           # optional: a triangulation of the points
        texture = "texture.png"               # optional: texture image (with u, v in points.csv)

        [groups]                              # point groups, by point name
        jaw = ["chin_0", "chin_1", ...]       # jaw points: guide jaw1 and jaw2
        lips = ["lip_upper_outer_0", ...]     # lip contour points: guide lips1-3
        larynx = ["neck_0", ...]              # larynx points: guide lar1
        lower_lip = [...]                     # needed for the lowerlip_teeth measure

        [guides]                              # optional; these are the defaults
        jaw1 = "jaw"
        lips1 = "lips"
        lips2 = "lips"
        lips3 = "lips"
        jaw2 = "jaw"
        lar1 = "larynx"

        [directions]                          # optional sign conventions (defaults shown)
        jaw1 = [0, -1, 0]                     # positive jaw1 moves the jaw points down

        [landmarks]                           # optional; needed by the measures
        nose_root = "nose_root"
        upper_incisor = "upper_incisor"
        lower_incisor = "lower_incisor"
        lip_upper_inner_mid = "..."
        lip_lower_inner_mid = "..."
        lip_upper_outer_mid = "..."
        lip_lower_outer_mid = "..."
        lip_corner_left = "..."
        lip_corner_right = "..."

``points.csv``
    Header ``name`` (and optionally ``u,v`` texture coordinates), one point per line, in the
    order of the model.

``visemes.csv``
    Header ``viseme,point,x,y,z``; one line per viseme and point; every viseme must give every
    point exactly once. Coordinates: origin at the nose root, x to the speaker's left, y up,
    z forward. Viseme labels: sustained vowels by German SAMPA (``a:``, ``@``), consonants in
    symmetric context as ``ctx + C + ctx`` (``aka``, ``uSu``), the rest position ``_``.

``triangles.csv``
    Header ``a,b,c``: three point names per line, counter-clockwise seen from the front.

In every CSV file, blank lines and lines starting with ``#`` are ignored.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ModelError
from ..fields import parse_number
from ..fileio import parse_toml, read_image, read_input_text
from .corpus import DEFAULT_DIRECTIONS, DEFAULT_GUIDES, Corpus
from .guided_pca import PARAMS

FORMAT = "festvis-corpus"
VERSION = 1
_UNITS = {"cm": 1.0, "mm": 0.1}


def _line_of(text: str, needle: str) -> int | None:
    """1-based line of the first occurrence of ``needle`` in ``text`` (for error messages)."""
    pos = text.find(needle)
    return None if pos < 0 else text.count("\n", 0, pos) + 1


def _read_text(path: Path) -> str:
    kind = "toml" if path.suffix.lower() == ".toml" else "csv"
    return read_input_text(path, "a corpus file (TOML or CSV)", kind=kind)


def _csv_rows(path: Path, header: tuple[str, ...], optional: tuple[str, ...] = ()) -> tuple[
        list[str], list[tuple[int, list[str]]]]:
    """Rows of a CSV file with their 1-based line numbers, after checking the header."""
    text = _read_text(path)
    rows: list[tuple[int, list[str]]] = []
    head: list[str] | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = [f.strip() for f in next(csv.reader([line]))]
        if head is None:
            head = [f.lower() for f in fields]
            missing = [h for h in header if h not in head]
            if missing:
                # quote the line only if it is recognisably a corpus header: a file named
                # by mistake (a system file) must not have its content printed
                ours = any(h in head for h in (*header, *optional, "x", "y", "z", "point"))
                got = (f"got {','.join(fields)}" if ours
                       else "the first line is not a corpus CSV header")
                raise InputError(f"header must name the columns {','.join(header)}"
                                 f"{' (optionally ' + ','.join(optional) + ')' if optional else ''}"
                                 f"; {got}", file=path, line=lineno)
            continue
        if len(fields) != len(head):
            raise InputError(f"expected {len(head)} fields ({','.join(head)}), got {len(fields)}",
                             file=path, line=lineno)
        rows.append((lineno, fields))
    if head is None:
        raise InputError(f"empty file; expected a header {','.join(header)}", file=path)
    return head, rows


#: Largest coordinate of a corpus point, in cm (after the unit scale): a head is a few
#: tens of cm; beyond this the numbers are a mistake (and overflow the triangulation).
MAX_COORDINATE_CM = 1e4


def corpus_toml_path(path: str | os.PathLike[str]) -> Path:
    """The ``corpus.toml`` of a corpus given as its directory or as the file itself."""
    p = Path(path)
    if p.is_dir():
        p = p / "corpus.toml"
    if not p.is_file():
        raise InputError("no such corpus (expected a directory with corpus.toml, or the "
                         "corpus.toml file)", file=path)
    return p


def _check_header(meta: dict[str, Any], text: str, toml_path: Path) -> float:
    """Check ``format``, ``version`` and ``units`` of a ``corpus.toml``; the unit scale.

    Returns
    -------
    float
        The factor that converts the corpus's coordinates to cm (1 for cm, 0.1 for mm).
    """
    if meta.get("format") != FORMAT:
        raise InputError(f"not a festvis corpus: expected format = \"{FORMAT}\"",
                         file=toml_path, line=_line_of(text, "format"))
    if meta.get("version") != VERSION:
        raise InputError(f"corpus format version {meta.get('version')!r} is not supported "
                         f"(this festvis reads version {VERSION})", file=toml_path,
                         line=_line_of(text, "version"))
    units = meta.get("units", "cm")
    if units not in _UNITS:
        raise InputError(f"units must be \"cm\" or \"mm\", got {units!r}", file=toml_path,
                         line=_line_of(text, "units"))
    return _UNITS[units]


def _read_points(pts_path: Path) -> tuple[list[str], list[tuple[float, float]] | None]:
    """The point names of ``points.csv`` in model order, and their texture coordinates.

    Returns
    -------
    names : list of str
        Unique, non-empty point names.
    uv : list of (u, v) or None
        The texture coordinates, or None when the file has no ``u, v`` columns.
    """
    head, rows = _csv_rows(pts_path, ("name",), ("u", "v"))
    names: list[str] = []
    seen: dict[str, int] = {}
    has_uv = "u" in head and "v" in head
    uv = []
    for line, f in rows:
        rec = dict(zip(head, f, strict=True))
        name = rec["name"]
        if not name:
            raise InputError("empty point name", file=pts_path, line=line)
        if name in seen:
            raise InputError(f"point {name!r} is listed twice (first on line {seen[name]})",
                             file=pts_path, line=line)
        seen[name] = line
        names.append(name)
        if has_uv:
            uv.append((parse_number(rec["u"], "u", file=pts_path, line=line),
                       parse_number(rec["v"], "v", file=pts_path, line=line)))
    if not names:
        raise InputError("no points", file=pts_path)
    return names, (uv if has_uv else None)


def _viseme_xyz(rec: dict[str, str], scale: float, vis_path: Path, line: int) -> list[float]:
    """One row's coordinates in cm, refused beyond :data:`MAX_COORDINATE_CM`."""
    xyz = [parse_number(rec[c], c, file=vis_path, line=line) * scale for c in ("x", "y", "z")]
    if not all(abs(v) <= MAX_COORDINATE_CM for v in xyz):
        raise InputError(f"point {rec['point']!r} lies {max(abs(v) for v in xyz):g} cm from "
                         f"the origin; a head's coordinates are within "
                         f"{MAX_COORDINATE_CM:g} cm", file=vis_path, line=line)
    return xyz


def _check_visemes_complete(lab_index: dict[str, int], filled: list[np.ndarray],
                            names: list[str], vis_path: Path) -> None:
    """Refuse a viseme that does not give every point (naming the first three it lacks)."""
    for lab, k in lab_index.items():
        missing = [names[i] for i in np.where(filled[k] == 0)[0]]
        if missing:
            more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
            raise InputError(f"viseme {lab!r} lacks point(s) {', '.join(missing[:3])}{more}",
                             file=vis_path)


def _read_visemes(vis_path: Path, pts_path: Path, names: list[str], index: dict[str, int],
                  scale: float) -> tuple[list[str], np.ndarray]:
    """The viseme labels of ``visemes.csv`` in first-seen order, and their point positions.

    Every viseme must give every point exactly once; there must be at least two visemes.

    Returns
    -------
    labels : list of str
        The viseme labels.
    data : np.ndarray
        ``(len(labels), len(names), 3)`` positions in cm.
    """
    head, rows = _csv_rows(vis_path, ("viseme", "point", "x", "y", "z"))
    labels: list[str] = []
    lab_index: dict[str, int] = {}
    blocks: list[np.ndarray] = []
    filled: list[np.ndarray] = []  # per viseme and point: the line that gave it (0: none)
    for line, f in rows:
        rec = dict(zip(head, f, strict=True))
        lab, pt = rec["viseme"], rec["point"]
        if not lab:
            raise InputError("empty viseme label", file=vis_path, line=line)
        if pt not in index:
            raise InputError(f"unknown point {pt!r} (not in {pts_path.name})", file=vis_path,
                             line=line)
        if lab not in lab_index:
            lab_index[lab] = len(labels)
            labels.append(lab)
            blocks.append(np.zeros((len(names), 3)))
            filled.append(np.zeros(len(names), dtype=np.int64))
        k, i = lab_index[lab], index[pt]
        if filled[k][i]:
            raise InputError(f"viseme {lab!r} gives point {pt!r} twice (first on line "
                             f"{filled[k][i]})", file=vis_path, line=line)
        filled[k][i] = line
        blocks[k][i] = _viseme_xyz(rec, scale, vis_path, line)
    if not labels:
        raise InputError("no visemes", file=vis_path)
    _check_visemes_complete(lab_index, filled, names, vis_path)
    if len(labels) < 2:
        raise ModelError("a corpus needs at least two visemes", file=vis_path)
    return labels, np.stack(blocks)


def _read_groups(meta: dict[str, Any], text: str, toml_path: Path,
                 index: dict[str, int]) -> dict[str, np.ndarray]:
    """The ``[groups]`` table: group name -> sorted unique point indices."""
    groups: dict[str, np.ndarray] = {}
    raw_groups = meta.get("groups", {})
    if not isinstance(raw_groups, dict):
        raise InputError("[groups] must be a table of name = [point names]", file=toml_path,
                         line=_line_of(text, "groups"))
    for g, members in raw_groups.items():
        if not isinstance(members, list) or not all(isinstance(m, str) for m in members):
            raise InputError(f"group {g!r} must be a list of point names", file=toml_path,
                             line=_line_of(text, g))
        bad = [m for m in members if m not in index]
        if bad:
            raise InputError(f"group {g!r} names unknown point {bad[0]!r}", file=toml_path,
                             line=_line_of(text, f'"{bad[0]}"') or _line_of(text, g))
        groups[g] = np.array(sorted({index[m] for m in members}), dtype=np.int64)
    return groups


def _read_guides(meta: dict[str, Any], text: str, toml_path: Path,
                 groups: dict[str, np.ndarray]) -> dict[str, str]:
    """The ``[guides]`` table over :data:`DEFAULT_GUIDES`: parameter -> group name.

    Every parameter's guide group must exist in ``groups`` and be non-empty, since guided
    PCA takes each parameter from its group's points.
    """
    guides = dict(DEFAULT_GUIDES)
    for k, v in meta.get("guides", {}).items():
        if k not in PARAMS:
            raise InputError(f"[guides] names unknown parameter {k!r}; the parameters are "
                             f"{', '.join(PARAMS)}", file=toml_path, line=_line_of(text, k))
        guides[k] = str(v)
    for k in PARAMS:
        if guides[k] not in groups:
            raise ModelError(f"parameter {k} is guided by group {guides[k]!r}, which [groups] "
                             f"does not define", file=toml_path,
                             line=_line_of(text, "[guides]") or _line_of(text, "[groups]"))
        if len(groups[guides[k]]) == 0:
            raise ModelError(f"group {guides[k]!r} (guide of {k}) is empty", file=toml_path,
                             line=_line_of(text, guides[k]))
    return guides


def _read_directions(meta: dict[str, Any], text: str,
                     toml_path: Path) -> dict[str, tuple[float, float, float]]:
    """The ``[directions]`` table over :data:`DEFAULT_DIRECTIONS`: parameter -> (x, y, z)."""
    directions = dict(DEFAULT_DIRECTIONS)
    for k, v in meta.get("directions", {}).items():
        if k not in PARAMS or not (isinstance(v, list) and len(v) == 3 and all(
                isinstance(c, int | float) for c in v)):
            raise InputError(f"[directions] {k} must be a parameter name = [x, y, z]",
                             file=toml_path, line=_line_of(text, k))
        directions[k] = (float(v[0]), float(v[1]), float(v[2]))
    return directions


def _read_landmarks(meta: dict[str, Any], text: str, toml_path: Path,
                    index: dict[str, int]) -> dict[str, int]:
    """The ``[landmarks]`` table: landmark name -> point index."""
    landmarks: dict[str, int] = {}
    for k, v in meta.get("landmarks", {}).items():
        if v not in index:
            raise InputError(f"landmark {k!r} names unknown point {v!r}", file=toml_path,
                             line=_line_of(text, k))
        landmarks[k] = index[v]
    return landmarks


def _read_triangles(tri_path: Path, index: dict[str, int]) -> np.ndarray:
    """The triangles of ``triangles.csv`` as an ``(n, 3)`` int32 array of point indices."""
    head, rows = _csv_rows(tri_path, ("a", "b", "c"))
    tris = []
    for line, f in rows:
        rec = dict(zip(head, f, strict=True))
        for c in ("a", "b", "c"):
            if rec[c] not in index:
                raise InputError(f"unknown point {rec[c]!r}", file=tri_path, line=line)
        tri = [index[rec[c]] for c in ("a", "b", "c")]
        if len(set(tri)) < 3:
            raise InputError("a triangle needs three different points", file=tri_path,
                             line=line)
        tris.append(tri)
    return np.array(tris, dtype=np.int32).reshape(-1, 3)


def read_corpus(path: str | os.PathLike[str]) -> Corpus:
    """Read a corpus in the text import format (see the module docstring).

    The files are read and checked in a fixed order (``corpus.toml``'s header, points,
    visemes, groups, guides, directions, landmarks, triangles, texture), so the first
    problem found is the one reported.

    Raises
    ------
    InputError
        For a malformed file (naming the file and line).
    ModelError
        For a corpus that is well-formed but unusable (e.g. a guide group that is missing).
    """
    toml_path = corpus_toml_path(path)
    text = _read_text(toml_path)
    meta = parse_toml(text, toml_path)
    scale = _check_header(meta, text, toml_path)
    base = toml_path.parent
    pts_path = base / str(meta.get("points", "points.csv"))
    names, uv = _read_points(pts_path)
    index = {n: i for i, n in enumerate(names)}
    vis_path = base / str(meta.get("visemes", "visemes.csv"))
    labels, data = _read_visemes(vis_path, pts_path, names, index, scale)
    groups = _read_groups(meta, text, toml_path, index)
    guides = _read_guides(meta, text, toml_path, groups)
    directions = _read_directions(meta, text, toml_path)
    landmarks = _read_landmarks(meta, text, toml_path, index)
    triangles = (_read_triangles(base / str(meta["triangles"]), index)
                 if "triangles" in meta else None)
    texture = None
    if "texture" in meta:
        tex_path = base / str(meta["texture"])
        if uv is None:
            raise InputError("a texture needs u, v columns in the points file", file=pts_path)
        texture = read_image(tex_path, "texture image")
    info: dict[str, Any] = {
        "name": str(meta.get("name", toml_path.parent.name)),
        "source": str(meta.get("source", "")),
        "synthetic": bool(meta.get("synthetic", False)),
        "units": "cm",
        "path": str(toml_path),
    }
    return Corpus(labels=tuple(labels), point_names=tuple(names), data=data, groups=groups,
                  guides=guides, landmarks=landmarks, directions=directions,
                  triangles=triangles, uv=np.array(uv) if uv is not None else None,
                  texture=texture, metadata=info)


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_corpus(corpus: Corpus, directory: str | os.PathLike[str]) -> Path:
    """Write ``corpus`` in the text import format into ``directory`` (created if needed).

    Coordinates are written in cm with 6 decimals (0.01 micrometre). Returns the path of the
    ``corpus.toml``. Texture images are not written.
    """
    from ..fileio import write_text_atomic

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    m = corpus.metadata
    lines = [f"format = {_toml_str(FORMAT)}", f"version = {VERSION}",
             f"name = {_toml_str(str(m.get('name', '')))}",
             f"source = {_toml_str(str(m.get('source', '')))}",
             f"synthetic = {'true' if m.get('synthetic') else 'false'}", 'units = "cm"',
             'points = "points.csv"', 'visemes = "visemes.csv"']
    if corpus.triangles is not None:
        lines.append('triangles = "triangles.csv"')
    lines += ["", "[groups]"]
    names = corpus.point_names
    for g in sorted(corpus.groups):
        members = ", ".join(_toml_str(names[i]) for i in corpus.groups[g])
        lines.append(f"{_toml_str(g)} = [{members}]")
    lines += ["", "[guides]"] + [f"{p} = {_toml_str(corpus.guides[p])}" for p in PARAMS]
    lines += ["", "[directions]"] + [
        f"{p} = [{', '.join(repr(float(c)) for c in corpus.directions[p])}]" for p in PARAMS
        if p in corpus.directions]
    lines += ["", "[landmarks]"] + [f"{_toml_str(k)} = {_toml_str(names[v])}"
                                    for k, v in sorted(corpus.landmarks.items())]
    write_text_atomic(d / "corpus.toml", "\n".join(lines) + "\n")
    buf = io.StringIO()
    buf.write("name" + (",u,v" if corpus.uv is not None else "") + "\n")
    for i, n in enumerate(names):
        buf.write(n + (f",{corpus.uv[i, 0]:.6f},{corpus.uv[i, 1]:.6f}" if corpus.uv is not None
                       else "") + "\n")
    write_text_atomic(d / "points.csv", buf.getvalue())
    buf = io.StringIO()
    buf.write("viseme,point,x,y,z\n")
    for k, lab in enumerate(corpus.labels):
        for i, n in enumerate(names):
            x, y, z = corpus.data[k, i]
            buf.write(f"{lab},{n},{x:.6f},{y:.6f},{z:.6f}\n")
    write_text_atomic(d / "visemes.csv", buf.getvalue())
    if corpus.triangles is not None:
        buf = io.StringIO()
        buf.write("a,b,c\n")
        for a, b, c in corpus.triangles:
            buf.write(f"{names[a]},{names[b]},{names[c]}\n")
        write_text_atomic(d / "triangles.csv", buf.getvalue())
    return d / "corpus.toml"
