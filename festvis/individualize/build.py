"""Individualize a base head model from a frontal and a profile photo (paper section 3).

The whole path, as pure functions over the base model and the landmarks:

1. neutralize the base model (rest position) and project it: frontal ``(x, y)`` and
   profile ``(z, y)`` (:mod:`~festvis.individualize.projections`);
2. find the reference points on it (:mod:`~festvis.individualize.reference`) and
   scale the photos' points to cm with the origin at the nose root
   (:mod:`~festvis.individualize.landmarks`);
3. DFFD (:mod:`~festvis.individualize.dffd`) moves every model point and every render
   vertex of each projection from the reference displacements;
4. merge the two deformed projections into 3D;
5. the new viseme corpus: every base viseme is carried through the same two
   deformation fields (``transfer="field"``: the deformation is a map of the plane, so
   a lowered jaw is moved where the person's jaw is; ``transfer="displacement"``
   instead adds each point's neutral displacement to every viseme);
6. guided PCA on the new corpus gives the new model, whose parameters keep the
   base model's sign conventions;
7. the texture: the frontal photo, or a cylindrical blend of both photos
   (:mod:`~festvis.individualize.texture`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import __version__
from ..errors import InputError, UsageError
from .dffd import Deformation2D, deform_direct, deform_incremental
from .landmarks import Landmarks, ScaledLandmarks, to_model_units
from .projections import VIEWS, merge, neutral_points, project
from .reference import Anchor, ReferencePoint, load_reference_points, points_for, resolve
from .texture import TEXTURE_MODES, Texture, cylindrical_texture, frontal_texture

METHODS = ("incremental", "direct")
TRANSFERS = ("field", "displacement")


@dataclass(frozen=True)
class Options:
    """How to individualize.

    Attributes
    ----------
    texture
        ``"frontal"`` (the paper's) or ``"cylindrical"``.
    method
        DFFD variant: ``"incremental"`` (the paper's: points inserted one by one) or
        ``"direct"`` (from the reference points only).
    order
        Insertion order of incremental DFFD: ``"index"``, ``"nearest"``, ``"farthest"``.
    transfer
        How the visemes follow: ``"field"`` or ``"displacement"`` (module docstring).
    y_weight
        Weight of the frontal photo's y when merging (the profile's is 1 - y_weight).
    margin
        Frame margin of the DFFD edge points, as a fraction of the head's size.
    texture_size
        (width, height) of a cylindrical texture, pixels.
    texture_alpha
        The base model's parameters (6,) of the expression the photos show (a smile, an
        open mouth: see :mod:`~festvis.individualize.auto`), or None for the rest
        position. The head is built at rest; its texture is taken where each vertex lies
        in that expression (the base model's motion from rest to it added), so that the
        lips take the colours of the photo's lips, not of its teeth.
    """

    texture: str = "frontal"
    method: str = "incremental"
    order: str = "index"
    transfer: str = "field"
    y_weight: float = 0.5
    margin: float = 0.25
    texture_size: tuple[int, int] = (1024, 1024)
    texture_alpha: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for value, allowed, what in ((self.texture, TEXTURE_MODES, "texture"),
                                     (self.method, METHODS, "method"),
                                     (self.transfer, TRANSFERS, "transfer")):
            if value not in allowed:
                raise UsageError(f"unknown {what} {value!r}; expected one of "
                                 + ", ".join(allowed))


@dataclass(frozen=True, eq=False)
class Individualized:
    """The result of :func:`individualize`.

    Attributes
    ----------
    model
        The new :class:`~festvis.model.ArticulatoryModel`.
    neutral
        (P, 3) the individualized neutral (rest) shape, cm, straight from DFFD.
    visemes
        (N, P, 3) the new viseme corpus, cm.
    fields
        view -> the 2D deformation field of that projection.
    scaled
        The landmarks in cm.
    report
        Figures for the user (scales, reference-point fit, guided-PCA fit); also in the
        model's metadata under ``individualized``.
    """

    model: Any
    neutral: np.ndarray
    visemes: np.ndarray
    fields: dict[str, Deformation2D]
    scaled: ScaledLandmarks
    report: dict[str, Any] = field(default_factory=dict)


def reference_positions(model, neutral: np.ndarray, side: str,
                        refs: tuple[ReferencePoint, ...] | None = None,
                        ) -> tuple[dict[str, Anchor], dict[str, dict[str, np.ndarray]]]:
    """Where the reference points lie on the base head, and their projections in each view.

    Returns the anchors (see :func:`~festvis.individualize.reference.resolve`) and, per
    view, name -> (2,) projected position in cm of the points marked in that view.
    """
    refs = load_reference_points() if refs is None else refs
    anchors = resolve(model, neutral, refs)
    proj = {view: {p.name: project(anchors[p.name].position, view)
                   for p in points_for(view, side, refs)} for view in VIEWS}
    return anchors, proj


def _check_marked(lm: Landmarks, expected: dict[str, dict[str, np.ndarray]]) -> None:
    for view in VIEWS:
        marked = lm.view(view).points
        missing = [n for n in expected[view] if n not in marked]
        if missing:
            raise InputError(f"the {view} photo lacks reference point(s) {', '.join(missing)} "
                             "(mark them with festvis annotate)", file=lm.source)
        unknown = sorted(set(marked) - set(expected[view]))
        if unknown:
            raise InputError(f"unknown {view} reference point(s) {', '.join(unknown)} for a "
                             f"{lm.side} profile", file=lm.source)


def _check_plausible(scaled: ScaledLandmarks, lm: Landmarks) -> None:
    """Catch the usual marking mistakes: left and right swapped, the wrong profile side."""
    f, p = scaled.front, scaled.profile
    for left, right in (("eye_outer_left", "eye_outer_right"), ("eye_inner_left",
                        "eye_inner_right"), ("lip_corner_left", "lip_corner_right")):
        if left in f and right in f and f[left][0] <= f[right][0]:
            raise InputError(f"in the front photo {left} lies left of {right}: 'left' is the "
                             "speaker's left, on the right of a frontal photo", file=lm.source)
    for name, pts in (("front", f), ("profile", p)):
        if "chin" in pts and pts["chin"][1] >= 0:
            raise InputError(f"in the {name} photo the chin is not below the nose root",
                             file=lm.source)
    if "nose_tip" in p and p["nose_tip"][0] <= 0:
        other = "left" if lm.side == "right" else "right"
        raise InputError(f"the profile photo's nose tip is behind the nose root for a "
                         f"{lm.side} profile: the photo shows the speaker's {other} side "
                         f"(set \"side\": \"{other}\")", file=lm.source)


def _sign_directions(model) -> dict[str, tuple[float, float, float]]:
    """Each parameter's direction in the base model: mean motion of its guide points."""
    out = {}
    for i, name in enumerate(model.PARAMS):
        guide = model.groups[model.guides[name]]
        d = model.basis[i][guide].mean(axis=0)
        out[name] = tuple(float(c) for c in d)
    return out


def _check_photo_sizes(landmarks: Landmarks, front_photo: np.ndarray,
                       profile_photo: np.ndarray) -> None:
    """Refuse photos whose pixel size differs from the one the landmarks were marked on."""
    for view, photo in (("front", front_photo), ("profile", profile_photo)):
        h, w = np.asarray(photo).shape[:2]
        if (w, h) != tuple(landmarks.view(view).size):
            raise InputError(f"the {view} photo is {w}x{h} pixels but the landmarks were marked "
                             f"on a {landmarks.view(view).size[0]}x"
                             f"{landmarks.view(view).size[1]} image", file=landmarks.source)


@dataclass(frozen=True)
class _Moved:
    """The base head moved in each view's 2D plane (by view: ``"front"``, ``"profile"``).

    Attributes
    ----------
    points
        The model's neutral points, (P, 2) per view.
    render
        The neutral render-mesh vertices, (V, 2) per view.
    visemes
        Every viseme's points, (N, P, 2) per view; only for ``transfer == "field"``.
    fields
        The 2D deformation of each view.
    """

    points: dict[str, np.ndarray]
    render: dict[str, np.ndarray]
    visemes: dict[str, np.ndarray]
    fields: dict[str, Deformation2D]


def _deform_views(neutral: np.ndarray, render_neutral: np.ndarray, visemes_base: np.ndarray,
                  base_proj: dict[str, dict[str, np.ndarray]],
                  target: dict[str, dict[str, np.ndarray]], opts: Options) -> _Moved:
    """Deform each view so the base model's reference points land on the marked ones.

    The deformation is fitted on the reference points and applied to the neutral points,
    the render mesh and (for ``transfer == "field"``) every viseme, all in that view's
    plane; ``around`` makes the field's margin cover all of them.
    """
    n_vis, n_pts = visemes_base.shape[:2]
    moved = _Moved(points={}, render={}, visemes={}, fields={})
    for view in VIEWS:
        names = list(base_proj[view])
        src = np.array([base_proj[view][n] for n in names])
        dst = np.array([target[view][n] for n in names])
        pts2 = project(neutral, view)
        render2 = project(render_neutral, view)
        visemes2 = project(visemes_base, view).reshape(-1, 2)
        around = np.concatenate([render2, visemes2])
        if opts.method == "incremental":
            out, fld = deform_incremental(src, dst, pts2, order=opts.order, margin=opts.margin,
                                          around=around)
        else:
            out, fld = deform_direct(src, dst, pts2, margin=opts.margin, around=around)
        moved.points[view] = out
        moved.fields[view] = fld
        moved.render[view] = fld(render2)
        if opts.transfer == "field":
            moved.visemes[view] = fld(visemes2).reshape(n_vis, n_pts, 2)
    return moved


def _reference_fit(new_neutral: np.ndarray, new_render: np.ndarray,
                   anchors: dict[str, Anchor], base_proj: dict[str, dict[str, np.ndarray]],
                   target: dict[str, dict[str, np.ndarray]]) -> dict[str, float]:
    """How well the merged 3D head reproduces each photo's points: RMS distance in mm."""
    ref_fit: dict[str, float] = {}
    for view in VIEWS:
        got = np.array([project((new_neutral if anchors[n].kind == "point" else new_render)
                                [anchors[n].index], view) for n in base_proj[view]])
        dst = np.array([target[view][n] for n in base_proj[view]])
        ref_fit[view] = float(np.sqrt(np.mean(np.sum((got - dst) ** 2, axis=1)))) * 10
    return ref_fit


def _texture(model, new_render: np.ndarray, front_photo: np.ndarray,
             profile_photo: np.ndarray, scaled: ScaledLandmarks, opts: Options) -> Texture:
    """The new head's texture from the photos (frontal or cylindrical, per ``opts``).

    With ``opts.texture_alpha`` the mesh is first posed in the photo's expression, so the
    photo is mapped onto the face as it was photographed.
    """
    tex_render = new_render
    if opts.texture_alpha is not None:  # the photo's expression, for the texture only
        from .projections import rest_alpha

        tex_render = new_render + (model.render_vertices(np.asarray(opts.texture_alpha))
                                   - model.render_vertices(rest_alpha(model)))
    if opts.texture == "frontal":
        return frontal_texture(tex_render, model.faces, front_photo, scaled, model.uv,
                               model.texture)
    return cylindrical_texture(tex_render, model.faces, front_photo, profile_photo, scaled,
                               model.uv, model.texture, size=opts.texture_size)


def _render_mesh(model, result, new_render: np.ndarray, tex: Texture):
    """The new render mesh: the base binding weights, offsets that make its neutral exact
    (:meth:`~festvis.model.articulatory.ArticulatoryModel.render_vertices` at the rest
    position; the fixed vertices, which stay where the mean shape puts them, there too).

    Returns
    -------
    RenderMesh
        Faces, uv and image of ``tex``; binding rows picked by ``tex.vertex_map``.
    """
    from ..model.build import RenderMesh
    from ..model.render_binding import RenderBinding

    b = model.binding
    rest = result.alpha[list(model.viseme_labels).index("_")] if model.has_viseme("_") \
        else np.zeros(len(model.PARAMS))
    new_rest_points = result.reconstruct(rest)
    offsets = new_render - np.einsum("vkc,vk->vc", new_rest_points[b.indices], b.weights)
    if model.fixed_vertices is not None:  # these stay where the mean shape puts them
        at_mean = new_render - np.einsum("vkc,vk->vc", result.mean[b.indices], b.weights)
        offsets[model.fixed_vertices] = at_mean[model.fixed_vertices]
    vm = tex.vertex_map
    binding = RenderBinding(indices=b.indices[vm], weights=b.weights[vm], offsets=offsets[vm])
    return RenderMesh(faces=tex.faces, uv=tex.uv, texture=tex.image, binding=binding)


def _report(model, landmarks: Landmarks, opts: Options, scaled: ScaledLandmarks,
            ref_fit: dict[str, float], result, n_reference: dict[str, int],
            tex: Texture) -> dict[str, Any]:
    """The individualization report stored in the new model's metadata (JSON-able)."""
    return {
        "festvis_version": __version__,
        "base_model": model.metadata.get("path") or "generic head",
        "landmarks": landmarks.source,
        "side": landmarks.side,
        "method": opts.method,
        "order": opts.order if opts.method == "incremental" else None,
        "transfer": opts.transfer,
        "texture": opts.texture,
        "scale_cm_per_px": {v: scaled.scale[v] for v in VIEWS},
        "scale_source": dict(scaled.scale_source),
        "reference_fit_rms_mm": ref_fit,
        "pca_rms_error_mm_mean": float(result.rms_error_mm.mean()),
        "pca_rms_error_mm_max": float(result.rms_error_mm.max()),
        "n_reference_points": n_reference,
        "photo_textured_triangles": int(tex.outer.sum()),
        "base_textured_triangles": int((~tex.outer).sum()),
    }


def individualize(model, landmarks: Landmarks, front_photo: np.ndarray,
                  profile_photo: np.ndarray, options: Options | None = None) -> Individualized:
    """Make a person's head model from a base model and the two photos' reference points.

    Parameters
    ----------
    model
        The base :class:`~festvis.model.ArticulatoryModel`.
    landmarks
        The reference points marked in the photos.
    front_photo, profile_photo
        (H, W, 3) uint8 photos (their sizes must match the landmark file's).
    options
        See :class:`Options`.

    Returns
    -------
    Individualized

    Raises
    ------
    InputError
        If the landmark file does not fit the photos or lacks reference points.
    """
    from ..model.corpus import Corpus
    from ..model.guided_pca import guided_pca

    opts = options or Options()
    _check_photo_sizes(landmarks, front_photo, profile_photo)
    neutral = neutral_points(model)
    anchors, base_proj = reference_positions(model, neutral, landmarks.side)
    _check_marked(landmarks, base_proj)
    scaled = to_model_units(landmarks, base_proj["front"], base_proj["profile"])
    _check_plausible(scaled, landmarks)
    target = {"front": scaled.front, "profile": scaled.profile}

    render_neutral = model.render_from_points(neutral)
    visemes_base = model.points(model.viseme_alpha)  # (N, P, 3)
    moved = _deform_views(neutral, render_neutral, visemes_base, base_proj, target, opts)
    new_neutral = merge(moved.points["front"], moved.points["profile"], opts.y_weight)
    new_render = merge(moved.render["front"], moved.render["profile"], opts.y_weight)
    ref_fit = _reference_fit(new_neutral, new_render, anchors, base_proj, target)
    if opts.transfer == "field":
        new_visemes = merge(moved.visemes["front"], moved.visemes["profile"], opts.y_weight)
    else:
        new_visemes = visemes_base + (new_neutral - neutral)[None]

    # guided PCA on the new corpus, with the base model's sign conventions
    corpus = Corpus(labels=tuple(model.viseme_labels), point_names=tuple(model.point_names),
                    data=new_visemes, groups=dict(model.groups), guides=dict(model.guides),
                    landmarks=dict(model.landmarks), directions=_sign_directions(model))
    guides = [corpus.groups[corpus.guides[name]] for name in model.PARAMS]
    result = guided_pca(corpus.data, guides, names=model.PARAMS, directions=corpus.directions)

    tex = _texture(model, new_render, front_photo, profile_photo, scaled, opts)
    render = _render_mesh(model, result, new_render, tex)
    report = _report(model, landmarks, opts, scaled, ref_fit, result,
                     {v: len(base_proj[v]) for v in VIEWS}, tex)
    new_model = _assemble(model, result, render, report, tex.vertex_map)
    return Individualized(new_model, new_neutral, new_visemes, moved.fields, scaled, report)


def _assemble(model, result, render, report: dict[str, Any],
              vertex_map: np.ndarray | None = None):
    from ..model.articulatory import ArticulatoryModel

    meta = {k: v for k, v in model.metadata.items() if k != "path"}
    meta.update({
        "source": f"individualized from {report['base_model']} with {report['landmarks']}",
        "individualized": report,
        "festvis_version": __version__,
        "variance_explained": {n: float(v) for n, v in
                               zip(model.PARAMS, result.variance_explained, strict=True)},
        "variance_explained_total": float(result.variance_explained.sum()),
        "rms_error_mm_max": float(result.rms_error_mm.max()),
        "rms_error_mm_mean": float(result.rms_error_mm.mean()),
    })
    new = ArticulatoryModel(
        mean=result.mean, basis=result.basis, viseme_labels=tuple(model.viseme_labels),
        viseme_alpha=result.alpha, point_names=tuple(model.point_names),
        groups={k: np.asarray(v, dtype=np.int64) for k, v in model.groups.items()},
        landmarks=dict(model.landmarks), guides=dict(model.guides),
        faces=np.asarray(render.faces, dtype=np.int32), uv=np.asarray(render.uv, dtype=float),
        texture=np.asarray(render.texture, dtype=np.uint8), binding=render.binding,
        variance_explained=result.variance_explained, rms_error_mm=result.rms_error_mm,
        metadata=meta)
    from dataclasses import replace

    from ..model.tongue_rig import transfer_rig

    fixed = model.fixed_vertices
    if fixed is not None and vertex_map is not None:
        fixed = fixed[vertex_map]  # the new mesh's vertices, as the binding's rows
    return replace(new, tongue_rig=transfer_rig(model.tongue_rig, model, new, vertex_map),
                   fixed_vertices=fixed)


def scaled_base(model, scaled: ScaledLandmarks, side: str) -> np.ndarray:
    """The baseline: the neutral base head scaled (about the nose root) to the landmarks.

    One isotropic least-squares scale over the reference points of both views — what
    one gets without DFFD. Returns (P, 3) cm.
    """
    neutral = neutral_points(model)
    _, base_proj = reference_positions(model, neutral, side)
    num = den = 0.0
    for view, target in (("front", scaled.front), ("profile", scaled.profile)):
        for name, b in base_proj[view].items():
            num += float(np.dot(b, target[name]))
            den += float(np.dot(b, b))
    return neutral * (num / den)
