"""Turn a corpus into an articulatory model: guided PCA plus the render mesh."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import __version__
from .articulatory import ArticulatoryModel
from .corpus import Corpus
from .guided_pca import PARAMS, GuidedPCAResult, guided_pca
from .render_binding import RenderBinding, identity_binding

#: Skin colour of the flat texture used when a corpus brings none (sRGB).
_SKIN = (214, 170, 145)


@dataclass(frozen=True, eq=False)
class RenderMesh:
    """A render mesh and how it follows the model points.

    Attributes
    ----------
    faces : ndarray (F, 3) int32
    uv : ndarray (V, 2) float, 0..1, v up
    texture : ndarray (H, W, 3) uint8, row 0 at the top
    binding : RenderBinding (V vertices)
    """

    faces: np.ndarray
    uv: np.ndarray
    texture: np.ndarray
    binding: RenderBinding


def corpus_render_mesh(corpus: Corpus, mean: np.ndarray) -> tuple[RenderMesh, str]:
    """The render mesh of a corpus without a generated head: its points, triangulated.

    Uses the corpus's own triangles if it has them; otherwise a Delaunay triangulation of the
    frontal projection (x, y) of the mean shape, leaving out triangles that join the upper and
    the lower inner lip (so the mouth can open). Returns the mesh and how it was made.
    """
    p = len(corpus.point_names)
    if corpus.triangles is not None and len(corpus.triangles):
        faces = np.asarray(corpus.triangles, dtype=np.int32)
        how = "corpus triangulation"
    else:
        from scipy.spatial import Delaunay, QhullError

        try:
            tri = Delaunay(mean[:, :2]).simplices.astype(np.int32)
        except (QhullError, ValueError) as exc:
            from ..errors import ModelError

            first = str(exc).strip().splitlines()[0] if str(exc).strip() else "Qhull failed"
            raise ModelError("cannot triangulate the mean shape's frontal projection "
                             f"({first}); give the corpus a triangles file") from None
        up = set(corpus.groups.get("lip_upper_inner", np.zeros(0, int)).tolist())
        lo = set(corpus.groups.get("lip_lower_inner", np.zeros(0, int)).tolist())
        keep = [not (set(t) & up and set(t) & lo) for t in tri.tolist()]
        faces = tri[np.asarray(keep, dtype=bool)]
        # counter-clockwise seen from the front (+z)
        a, b, c = (mean[faces[:, i], :2] for i in range(3))
        cross = ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                 - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
        faces[cross < 0] = faces[cross < 0][:, [0, 2, 1]]
        how = DELAUNAY
    if corpus.uv is not None:
        uv = np.asarray(corpus.uv, dtype=np.float64)
    else:
        lo_, hi_ = mean[:, :2].min(axis=0), mean[:, :2].max(axis=0)
        uv = (mean[:, :2] - lo_) / np.where(hi_ > lo_, hi_ - lo_, 1.0)
    tex = corpus.texture if corpus.texture is not None else np.array(
        [[_SKIN]], dtype=np.uint8)
    return RenderMesh(faces=faces, uv=uv, texture=np.asarray(tex, dtype=np.uint8),
                      binding=identity_binding(p)), how


#: How :func:`corpus_render_mesh` says that it fell back to a triangulation of the points.
DELAUNAY = "automatic Delaunay triangulation of the frontal projection"


def bundled_render_mesh(corpus: Corpus) -> tuple[RenderMesh, str] | None:
    """The bundled head's render mesh, bound to ``corpus``'s points, if it measures the same.

    A measured corpus of the bundled head's points (the paper's 283 beads, named as the
    bundled head names them) drives that head's dense render mesh -- skin, lips, oral
    cavity, teeth -- through its points, as the paper's clone does: each render vertex is
    the bundled binding's fixed combination of points plus offset, so it follows the
    corpus's points wherever they are. ``None`` when the point names differ or the
    corpus brings its own triangles (then its own mesh is used).
    """
    if corpus.triangles is not None and len(corpus.triangles):
        return None
    from . import load_model

    head = load_model()
    if tuple(corpus.point_names) != tuple(head.point_names):
        return None
    mesh = RenderMesh(faces=np.asarray(head.faces, dtype=np.int32),
                      uv=np.asarray(head.uv, dtype=np.float64),
                      texture=np.asarray(head.texture, dtype=np.uint8), binding=head.binding)
    return mesh, (f"the bundled head's render mesh ({head.n_vertices} vertices), bound to the "
                  f"corpus's {len(corpus.point_names)} points, which it names as the bundled "
                  f"head does")


def build_model(
    corpus: Corpus,
    render: RenderMesh | None = None,
    *,
    metadata: dict[str, Any] | None = None,
) -> tuple[ArticulatoryModel, GuidedPCAResult]:
    """Build an articulatory model from ``corpus`` by guided PCA.

    Parameters
    ----------
    corpus : Corpus
    render : RenderMesh, optional
        A render mesh bound to the points (the generic head brings a dense one); by default
        the bundled head's mesh when the corpus has the bundled head's points and no
        triangles (:func:`bundled_render_mesh`), else the corpus points themselves
        (:func:`corpus_render_mesh`).
    metadata : dict, optional
        Extra metadata merged over the corpus's.

    Returns
    -------
    (ArticulatoryModel, GuidedPCAResult)
    """
    guides = [corpus.groups[corpus.guides[name]] for name in PARAMS]
    result = guided_pca(corpus.data, guides, names=PARAMS, directions=corpus.directions)
    meta: dict[str, Any] = {
        "units": "cm",
        "origin": "nose root",
        "axes": "x speaker's left, y up, z forward",
        "festvis_version": __version__,
        "synthetic": False,
        "source": "",
    }
    meta.update({k: v for k, v in corpus.metadata.items() if k != "path"})
    if "path" in corpus.metadata:
        meta.setdefault("corpus", str(corpus.metadata["path"]))
    if render is None:
        render, how = bundled_render_mesh(corpus) or corpus_render_mesh(corpus, result.mean)
        meta["render_mesh"] = how
    meta.update(metadata or {})
    meta["variance_explained"] = {n: float(v) for n, v in
                                  zip(PARAMS, result.variance_explained, strict=True)}
    meta["variance_explained_total"] = float(result.variance_explained.sum())
    meta["rms_error_mm_max"] = float(result.rms_error_mm.max())
    meta["rms_error_mm_mean"] = float(result.rms_error_mm.mean())
    meta["n_visemes"] = len(corpus.labels)
    meta["n_points"] = len(corpus.point_names)
    model = ArticulatoryModel(
        mean=result.mean,
        basis=result.basis,
        viseme_labels=tuple(corpus.labels),
        viseme_alpha=result.alpha,
        point_names=tuple(corpus.point_names),
        groups={k: np.asarray(v, dtype=np.int64) for k, v in corpus.groups.items()},
        landmarks=dict(corpus.landmarks),
        guides={n: corpus.guides[n] for n in PARAMS},
        faces=np.asarray(render.faces, dtype=np.int32),
        uv=np.asarray(render.uv, dtype=np.float64),
        texture=np.asarray(render.texture, dtype=np.uint8),
        binding=render.binding,
        variance_explained=result.variance_explained,
        rms_error_mm=result.rms_error_mm,
        metadata=meta,
    )
    return model, result
