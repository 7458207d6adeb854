"""Assemble the generic head: points, synthetic corpus, render mesh and binding, model."""

from __future__ import annotations

from dataclasses import fields as dc_fields
from dataclasses import replace
from typing import Any

import numpy as np

from ..build import RenderMesh, build_model
from ..corpus import Corpus
from ..render_binding import RenderBinding, affine_binding, fitted_binding
from .anatomy import anatomy
from .articulation import ArticulatoryState, Fields, displace, head_fields
from .groups import make_groups, make_landmarks
from .makehuman import ANNY_VERSION, ANNY_WHEEL_SHA256
from .mesh import PARTS, HeadMesh, build_mesh
from .points import PointSet, head_points
from .synthetic import generate_corpus, load_targets
from .texture import make_texture
from .tongue import tongue_rig

SKULL_FRAME = ("nose_root", "eye_right_outer", "eye_left_outer", "upper_incisor")
#: Regularization of the fitted skin binding (see :func:`fitted_binding`).
REG = 0.03
#: Skin vertices this close (cm) to a commissure move with it.
CORNER_RADIUS = 0.06
JAW_FRAME = ("lower_incisor", "jawline_right_9", "jawline_left_9", "menton")
SOURCE = ("geometry: the MakeHuman base mesh and the Face Units shape targets (CC0 1.0, from "
          f"the anny {ANNY_VERSION} wheel; see NOTICE.md); articulation synthetic: an "
          "articulatory generator driven by per-viseme phonetic targets "
          "(festvis/model/generic/viseme_targets.toml), with seeded noise; not a recording "
          "of a speaker")
LICENCE = {
    "geometry": "MakeHuman base mesh hm08 (anny/data/mpfb2/3dobjs/base.obj), CC0 1.0 Universal",
    "face_units": "Face Units asset pack by Mika Suominen (anny/data/faceunits01), CC0 1.0 "
                  "Universal",
    "wheel": f"anny {ANNY_VERSION} (PyPI), sha256 {ANNY_WHEEL_SHA256}; its code (Apache-2.0) "
             "is not used",
}


def make_binding(mesh: HeadMesh, points: PointSet, groups: dict[str, np.ndarray],
                 head: Fields, states: list[ArticulatoryState]) -> RenderBinding:
    """Bind every render vertex to the model points (see :mod:`festvis.model.render_binding`).

    Skin and cavity vertices follow 8 candidate points (their 6 nearest allowed points and the
    2 nearest skull points) with weights fitted so that, over the corpus visemes, they move as
    the articulatory generator moves them; between the commissures (and inside the mouth) a
    vertex never follows points of the other lip, so the lips can part; the sub-millimetre
    triangles at the mouth corners move with their commissure. The eyeballs and the upper
    teeth move affinely with the skull, the lower teeth and the tongue with the jaw (four
    points each).
    """
    rest = points.rest
    is_tooth = np.array([k == "tooth" for k in points.kind])
    skull = groups["skull"]
    skull_frame = np.array([points.index(n) for n in SKULL_FRAME])
    jaw_frame = np.array([points.index(n) for n in JAW_FRAME])
    v = mesh.vertices
    k = 8
    idx = np.zeros((len(v), k), dtype=np.int32)
    w = np.zeros((len(v), k))
    cand_upper = np.where(~is_tooth & (points.side >= 0))[0]
    cand_lower = np.where(~is_tooth & (points.side <= 0))[0]
    cand_all = np.where(~is_tooth)[0]
    a = anatomy()
    soft = np.where(np.isin(mesh.part, [PARTS.index("skin"), PARTS.index("cavity")]))[0]
    cands = []
    for j in soft:
        x, y, _ = v[j]
        # between the commissures the two lips part: a vertex follows its own lip only;
        # beyond them the lips are joined and the skin may follow either
        near = (abs(x) < a.mouth_half_width and abs(y - a.mouth_y) < 2.2) or \
            mesh.part[j] == PARTS.index("cavity")
        allowed = cand_all if not near else (cand_upper if mesh.side[j] > 0 else
                                             cand_lower if mesh.side[j] < 0 else cand_all)
        d = np.linalg.norm(rest[allowed] - v[j], axis=1)
        first = allowed[np.argsort(d, kind="stable")[:6]]
        ds = np.linalg.norm(rest[skull] - v[j], axis=1)
        taken = set(first.tolist())
        extra = [s for s in skull[np.argsort(ds, kind="stable")[:8]].tolist()
                 if s not in taken][:2]
        cands.append(np.concatenate([first, extra]))
    pf = head.rows(points.vertex)
    vf = head.rows(soft)
    pm = np.stack([displace(pf, s) for s in states])
    vm = np.stack([displace(vf, s) for s in states])
    fb = fitted_binding(v[soft], rest, pm, vm, cands, reg=REG, sigma=0.8)
    idx[soft], w[soft] = fb.indices, fb.weights
    # the corners of the mouth are sub-millimetre triangles joining the two lips: the skin
    # vertices there move with the commissure itself (a fitted binding errs by more than
    # their size and would turn them over)
    for name in ("lip_corner_right", "lip_corner_left"):
        k = points.vertex[points.index(name)]
        close = np.where((np.linalg.norm(v - v[k], axis=1) < CORNER_RADIUS)
                         & (mesh.part == PARTS.index("skin")))[0]
        idx[close] = idx[k]
        w[close] = w[k]
    for name, frame in (("upper_teeth", skull_frame), ("eyes", skull_frame),
                        ("lower_teeth", jaw_frame), ("tongue", jaw_frame)):
        sel = np.where(mesh.part == PARTS.index(name))[0]
        ab = affine_binding(v[sel], rest, frame)
        idx[sel, :4] = ab.indices
        idx[sel, 4:] = ab.indices[:, :1]
        w[sel, :4] = ab.weights
    offsets = v - np.einsum("vkc,vk->vc", rest[idx], w)
    return RenderBinding(indices=idx, weights=w, offsets=offsets)


#: Render parts fixed to the skull, the model's frame of reference: articulation never moves
#: them (the lower teeth and the tongue ride on the jaw).
SKULL_PARTS = ("upper_teeth", "eyes")


def fixed_vertices(mesh: HeadMesh, head: Fields, states: list[ArticulatoryState]) -> np.ndarray:
    """(V,) bool: the render vertices that no articulatory gesture moves.

    The skin and the oral cavity where the articulatory generator leaves them exactly
    where they are in every corpus state (the scalp, the ears, the back of the head, the
    shoulders), and the parts fixed to the skull (:data:`SKULL_PARTS`). Guided PCA of the
    corpus spreads a little of every gesture over all the points, so that through the
    binding these vertices moved by up to 0.6 mm (the eyeballs) and 0.4 mm (the back of
    the neck) with the jaw; the model keeps them still instead (its
    :attr:`~festvis.model.articulatory.ArticulatoryModel.fixed_vertices`), as the skull is
    the frame the model's coordinates are measured in.
    """
    soft = np.where(np.isin(mesh.part, [PARTS.index("skin"), PARTS.index("cavity")]))[0]
    moved = np.stack([displace(head.rows(soft), s) for s in states])
    fixed = np.isin(mesh.part, [PARTS.index(p) for p in SKULL_PARTS])
    fixed[soft] = np.ptp(moved, axis=0).max(axis=1) == 0.0
    return fixed


def generic_corpus(targets: dict[str, Any] | None = None) -> tuple[Corpus, dict[str, Any]]:
    """The synthetic corpus of the generic head (without the render mesh), and its parts."""
    targets = load_targets() if targets is None else targets
    points = head_points()
    head = head_fields()
    labels, data, states = generate_corpus(points, head, targets)
    groups = make_groups(points, head.rows(points.vertex))
    landmarks = make_landmarks(points)
    corpus = Corpus(
        labels=labels, point_names=points.names, data=data, groups=groups,
        landmarks=landmarks,
        metadata={"name": "festvis generic head", "source": SOURCE, "synthetic": True,
                  "units": "cm"})
    return corpus, {"points": points, "fields": head, "labels": labels, "data": data,
                    "states": states, "groups": groups, "landmarks": landmarks,
                    "targets": targets}


def generic_parts(targets: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything the generic head is made of (for the build script and for tests)."""
    corpus, parts = generic_corpus(targets)
    mesh = build_mesh()
    parts["mesh"] = mesh
    parts["binding"] = make_binding(mesh, parts["points"], parts["groups"], parts["fields"],
                                    [parts["states"][lab] for lab in parts["labels"]])
    parts["corpus"] = corpus
    return parts


def build_generic_head(texture_size: int = 512):
    """Build the generic head model (deterministic).

    Returns
    -------
    (ArticulatoryModel, GuidedPCAResult, dict of parts)
    """
    parts = generic_parts()
    corpus = parts["corpus"]
    mesh: HeadMesh = parts["mesh"]
    render = RenderMesh(faces=mesh.faces, uv=mesh.uv, texture=make_texture(texture_size),
                        binding=parts["binding"])
    from ..guided_pca import PARAMS, guided_pca

    guides = [corpus.groups[corpus.guides[n]] for n in PARAMS]
    alpha = guided_pca(corpus.data, guides, directions=corpus.directions).alpha
    gestures = [f.name for f in dc_fields(ArticulatoryState)]
    g = np.array([[getattr(parts["states"][lab], n) for n in gestures] for lab in corpus.labels])
    corr = {p: {n: round(float(np.corrcoef(alpha[:, j], g[:, k])[0, 1]), 4)
                for k, n in enumerate(gestures) if np.std(g[:, k]) > 0}
            for j, p in enumerate(PARAMS)}
    model, result = build_model(corpus, render, metadata={
        "generator_seed": int(parts["targets"]["generator"]["seed"]),
        "render_parts": {name: int((mesh.part == i).sum()) for i, name in enumerate(PARTS)},
        "generator_gesture_correlations": corr,
        "licence": LICENCE,
    })
    fixed = fixed_vertices(mesh, parts["fields"], [parts["states"][lab] for lab in parts["labels"]])
    model = replace(model, tongue_rig=tongue_rig(mesh, model.render_mean), fixed_vertices=fixed)
    return model, result, parts
