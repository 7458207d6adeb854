"""Assemble the generic head: points, synthetic corpus, render mesh and binding, model."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..build import RenderMesh, build_model
from ..corpus import Corpus
from ..render_binding import RenderBinding, affine_binding, fitted_binding
from .articulation import ArticulatoryState, Weights, displace, point_weights
from .groups import make_groups, make_landmarks
from .mesh import PARTS, HeadMesh, build_mesh
from .points import PointSet, make_points
from .surface import MOUTH_HALF_WIDTH, MOUTH_Y
from .synthetic import generate_corpus, load_targets
from .texture import make_texture

SKULL_FRAME = ("nose_root", "eye_right_outer", "eye_left_outer", "upper_incisor")
JAW_FRAME = ("lower_incisor", "jawline_right_9", "jawline_left_9", "menton")
SOURCE = ("synthetic: procedural head geometry and an articulatory generator driven by "
          "per-viseme phonetic targets (festvis/model/generic/viseme_targets.toml), with seeded "
          "noise; not a recording of a speaker")


def _zones(points: PointSet) -> np.ndarray:
    """+1 / -1 for points near the mouth on the upper / lower lip side, else 0."""
    x, y = points.rest[:, 0], points.rest[:, 1]
    near = (np.abs(x) < MOUTH_HALF_WIDTH + 0.7) & (np.abs(y - MOUTH_Y) < 1.9)
    return np.where(near, points.side, 0)


def make_binding(mesh: HeadMesh, points: PointSet, groups: dict[str, np.ndarray],
                 states: list[ArticulatoryState]) -> RenderBinding:
    """Bind every render vertex to the model points (see :mod:`festvis.model.render_binding`).

    Skin vertices follow 8 candidate points (their 6 nearest allowed points and the 2 nearest
    skull points) with weights fitted so that, over the corpus visemes, they move as the
    articulatory generator moves them; near the mouth a vertex never follows points of the other
    lip, so the lips can part. The inner lips and the front of the oral tube copy the weights of
    their lip-edge vertex; the back of the tube and the teeth move affinely with the skull or the
    jaw frame (four points each).
    """
    rest = points.rest
    zone = _zones(points)
    is_tooth = np.array([k == "tooth" for k in points.kind])
    skull = groups["skull"]
    skull_frame = np.array([points.index(n) for n in SKULL_FRAME])
    jaw_frame = np.array([points.index(n) for n in JAW_FRAME])
    v = mesh.vertices
    k = 8
    idx = np.zeros((len(v), k), dtype=np.int32)
    w = np.zeros((len(v), k))
    cand_upper = np.where(~is_tooth & (zone >= 0))[0]
    cand_lower = np.where(~is_tooth & (zone <= 0))[0]
    cand_all = np.where(~is_tooth)[0]
    skin = np.where(mesh.part == PARTS.index("skin"))[0]
    cands = []
    for j in skin:
        x, y, _ = v[j]
        near = abs(x) < MOUTH_HALF_WIDTH + 0.9 and abs(y - MOUTH_Y) < 2.2
        allowed = cand_all if not near else (cand_upper if mesh.side[j] > 0 else
                                             cand_lower if mesh.side[j] < 0 else cand_all)
        d = np.linalg.norm(rest[allowed] - v[j], axis=1)
        first = allowed[np.argsort(d, kind="stable")[:6]]
        ds = np.linalg.norm(rest[skull] - v[j], axis=1)
        taken = set(first.tolist())
        extra = [s for s in skull[np.argsort(ds, kind="stable")[:8]].tolist()
                 if s not in taken][:2]
        cands.append(np.concatenate([first, extra]))
    soft = np.ones(len(skin), dtype=bool)
    vw = point_weights(v[skin], mesh.side[skin], soft)
    pw = point_weights(rest, points.side, ~is_tooth)
    pm = np.stack([displace(rest, pw, s) for s in states])
    vm = np.stack([displace(v[skin], vw, s) for s in states])
    fb = fitted_binding(v[skin], rest, pm, vm, cands, reg=0.03, sigma=0.8)
    idx[skin], w[skin] = fb.indices, fb.weights
    for name, frame in (("upper_teeth", skull_frame), ("lower_teeth", jaw_frame),
                        ("tongue", jaw_frame)):
        sel = np.where(mesh.part == PARTS.index(name))[0]
        ab = affine_binding(v[sel], rest, frame)
        idx[sel, :4] = ab.indices
        idx[sel, 4:] = ab.indices[:, :1]
        w[sel, :4] = ab.weights
    back = np.where(mesh.part == PARTS.index("cavity_back"))[0]
    for j in back:
        fu = affine_binding(v[j:j + 1], rest, skull_frame)
        fl = affine_binding(v[j:j + 1], rest, jaw_frame)
        share = {1: 1.0, -1: 0.0}.get(int(mesh.side[j]), 0.5)
        idx[j] = np.concatenate([fu.indices[0], fl.indices[0]])
        w[j] = np.concatenate([share * fu.weights[0], (1 - share) * fl.weights[0]])
    copied = np.where(mesh.source >= 0)[0]
    idx[copied] = idx[mesh.source[copied]]
    w[copied] = w[mesh.source[copied]]
    offsets = v - np.einsum("vkc,vk->vc", rest[idx], w)
    return RenderBinding(indices=idx, weights=w, offsets=offsets)


def generic_corpus(targets: dict[str, Any] | None = None) -> tuple[Corpus, dict[str, Any]]:
    """The synthetic corpus of the generic head (without the render mesh), and its parts."""
    targets = load_targets() if targets is None else targets
    points = make_points()
    weights: Weights = point_weights(points.rest, points.side,
                                     np.array([k != "tooth" for k in points.kind]))
    labels, data, states = generate_corpus(points, weights, targets)
    groups = make_groups(points, weights)
    landmarks = make_landmarks(points)
    corpus = Corpus(
        labels=labels, point_names=points.names, data=data, groups=groups,
        landmarks=landmarks,
        metadata={"name": "festvis generic head", "source": SOURCE, "synthetic": True,
                  "units": "cm"})
    return corpus, {"points": points, "weights": weights, "labels": labels, "data": data,
                    "states": states, "groups": groups, "landmarks": landmarks,
                    "targets": targets}


def generic_parts(targets: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything the generic head is made of (for the build script and for tests)."""
    corpus, parts = generic_corpus(targets)
    mesh = build_mesh()
    parts["mesh"] = mesh
    parts["binding"] = make_binding(mesh, parts["points"], parts["groups"],
                                    [parts["states"][lab] for lab in parts["labels"]])
    parts["corpus"] = corpus
    return parts


def build_generic_head(texture_size: int = 1024):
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
    from dataclasses import fields as dc_fields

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
    })
    return model, result, parts
