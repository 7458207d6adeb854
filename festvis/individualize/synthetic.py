"""A synthetic person with known ground truth: to test and demonstrate individualization.

:func:`make_synthetic_person` deforms a model's head by a known smooth map
(:func:`smooth_deformation`), renders the deformed neutral head from the front and
from the speaker's right with festvis's own renderer (a long lens: 2 degrees field of
view, nearly orthographic, as a portrait photographer's telephoto), and "marks" the
reference points by projecting the deformed head's reference points into those
photos through the cameras, with Gaussian noise of ``noise_px`` pixels. Its ground
truth is the deformed neutral shape and every deformed viseme.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .landmarks import KnownDistance, Landmarks, ViewLandmarks, write_landmarks
from .projections import neutral_points
from .reference import load_reference_points, points_for, resolve

#: How far (cm) below the chin the synthetic photos show the neck (where a longer mesh is cut).
PORTRAIT_BELOW_CHIN = 3.0


def smooth_deformation(points: np.ndarray) -> np.ndarray:
    """The known deformation (..., 3) -> (..., 3), cm; it keeps the nose root at the origin.

    A narrower neck and a broader skull (x scaled by 1.06 + 0.005 y), a shorter lower
    face (y scaled by 0.96 + 0.002 y), a slightly deeper head (z × 1.03), a longer
    nose (up to 3 mm more forward around y = -4.5) and a stronger chin (2.5 mm
    forward around y = -10).
    """
    p = np.asarray(points, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    front = 1.0 / (1.0 + np.exp(-2.0 * z))  # ~1 in front of the face, ~0 behind it
    z_new = (1.03 * z + 0.3 * np.exp(-((y + 4.5) / 2.0) ** 2) * front
             + 0.25 * np.exp(-((y + 10.0) / 2.0) ** 2) / (1.0 + np.exp(-(z + 2.0))))
    return np.stack([x * (1.06 + 0.005 * y), y * (0.96 + 0.002 * y), z_new], axis=-1)


def person_texture(texture: np.ndarray) -> np.ndarray:
    """The synthetic person's own skin and hair: the base texture, tanned (uint8 RGB).

    Different from the base head's colours, so that what a texture takes from the
    photos can be told from what it keeps of the base model.
    """
    t = np.asarray(texture, dtype=float)
    return np.clip(np.rint(t * np.array([0.93, 0.76, 0.62])), 0, 255).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class SyntheticPerson:
    """Photos, landmarks and the ground truth of a synthetic person.

    Attributes
    ----------
    front, profile
        (H, W, 3) uint8 rendered photos (the profile shows the speaker's right side).
    landmarks
        The reference points "marked" in them (projected, with noise).
    neutral
        (P, 3) the true neutral shape, cm.
    visemes
        (N, P, 3) the true shape of every corpus viseme, cm.
    """

    front: np.ndarray
    profile: np.ndarray
    landmarks: Landmarks
    neutral: np.ndarray
    visemes: np.ndarray


def _posed(model, neutral: np.ndarray, anchors, alpha, deformation
           ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The deformed render vertices (V, 3) in pose ``alpha`` (None: at rest) and where
    each reference point's anchor lies on them (name -> (3,), cm)."""
    posed = neutral if alpha is None else model.points(np.asarray(alpha, dtype=float))
    posed_verts = model.render_from_points(posed)
    marks = {n: posed[a.index] if a.kind == "point" else posed_verts[a.index]
             for n, a in anchors.items()}
    names = list(marks)
    moved = deformation(np.array([marks[n] for n in names]))
    return deformation(posed_verts), dict(zip(names, moved, strict=True))


def _eye_distance(anchors, deformation) -> KnownDistance:
    """The person's true outer eye-corner distance, as a measured distance (cm, 2 decimals)."""
    a, b = deformation(np.array([anchors["eye_outer_left"].position,
                                 anchors["eye_outer_right"].position]))
    return KnownDistance("front", "eye_outer_left", "eye_outer_right",
                         round(float(np.linalg.norm(a - b)), 2))


def make_synthetic_person(model, *, size: tuple[int, int] = (480, 640), fov_y: float = 2.0,
                          noise_px: float = 1.0, seed: int = 0, deformation=smooth_deformation,
                          known_distance: bool = True, backend: str = "moderngl",
                          texture: np.ndarray | None = None, lights=None,
                          ambient: float | None = None,
                          alpha: np.ndarray | None = None) -> SyntheticPerson:
    """Deform ``model``'s head, render two photos and mark its reference points.

    Parameters
    ----------
    model
        The base :class:`~festvis.model.ArticulatoryModel`.
    size
        Photo (width, height), pixels.
    fov_y
        Vertical field of view of the cameras, degrees (small: nearly orthographic).
    noise_px
        Standard deviation of the marking noise, pixels.
    seed
        Seed of the noise.
    deformation
        The known map applied to every point and render vertex.
    known_distance
        Record the true distance between the outer eye corners (as a measured
        distance) in the landmark file; without it the scale comes from the base model.
    backend
        Renderer backend.
    texture
        The person's texture image (on the base model's uv); default
        :func:`person_texture` of the base texture.
    lights, ambient
        The scene's :class:`~festvis.render.scene.Light` tuple and ambient level; default
        the renderer's (varied for the training renders of ``scripts/fit_mesh_points.py``).
    alpha
        The articulation the photos show (default: the rest position); the reference
        points are marked where they lie in that pose. The ground truth stays the neutral
        shape and the visemes.
    """
    from ..render.base import create_renderer
    from ..render.camera import frame_camera
    from ..render.scene import Scene

    rng = np.random.default_rng(seed)
    neutral = neutral_points(model)
    anchors = resolve(model, neutral)
    target = deformation(neutral)
    verts, marks = _posed(model, neutral, anchors, alpha, deformation)
    from ..render.animate import head_vertices

    # a portrait of the head and neck: a mesh that goes on to the shoulders is cut where the
    # head framing ends (the outline rules of the neck assume a neck, not shoulders, below it)
    keep = head_vertices(model, below_chin=PORTRAIT_BELOW_CHIN)
    faces = model.faces[keep[model.faces].all(axis=1)]
    head = verts[keep]
    bounds = np.array([head.min(axis=0), head.max(axis=0)])
    skin = person_texture(model.texture) if texture is None else np.asarray(texture, np.uint8)
    photos: dict[str, np.ndarray] = {}
    views: dict[str, ViewLandmarks] = {}
    refs = load_reference_points()
    light = {k: v for k, v in (("lights", lights), ("ambient", ambient)) if v is not None}
    for view, camera_view in (("front", "front"), ("profile", "profile")):
        camera = frame_camera(bounds, camera_view, size, fov_y=fov_y, margin=0.1)
        scene = Scene(faces=faces, n_vertices=len(verts), camera=camera, size=size,
                      uv=model.uv, texture=skin, background=(0.85, 0.87, 0.9), **light)
        with create_renderer(scene, backend) as renderer:
            photos[view] = renderer.render(verts)
        names = [p.name for p in points_for(view, "right", refs)]
        px = camera.project(np.array([marks[n] for n in names]), size)
        px = px + rng.normal(scale=noise_px, size=px.shape)
        px = np.clip(px, 0.0, [size[0], size[1]])
        views[view] = ViewLandmarks(size, {n: (float(u), float(v)) for n, (u, v)
                                           in zip(names, px, strict=True)},
                                    image=f"{view}.png")
    kd = _eye_distance(anchors, deformation) if known_distance else None
    lm = Landmarks(views["front"], views["profile"], "right", kd, "synthetic")
    visemes = deformation(model.points(model.viseme_alpha))
    return SyntheticPerson(photos["front"], photos["profile"], lm, target, visemes)


def target_model(model, person: SyntheticPerson, deformation=smooth_deformation):
    """The target head as a model (its neutral shape, the base's articulation, its texture).

    For rendering the person the way an individualized model is rendered, e.g. to
    compare their pictures; its visemes are the base's motions added to the target's
    neutral shape (not the deformed visemes of ``person.visemes``).
    """
    import dataclasses

    neutral = neutral_points(model)
    verts = deformation(model.render_from_points(neutral))
    b = model.binding
    offsets = verts - np.einsum("vkc,vk->vc", person.neutral[b.indices], b.weights)
    rest = model.alpha_of("_") if model.has_viseme("_") else np.zeros(len(model.PARAMS))
    mean = person.neutral - np.tensordot(rest, model.basis, axes=(0, 0))
    return dataclasses.replace(model, mean=mean, binding=dataclasses.replace(b, offsets=offsets),
                               texture=person_texture(model.texture))


def write_synthetic_person(person: SyntheticPerson, directory: str | Path) -> dict[str, Path]:
    """Write ``front.png``, ``profile.png``, ``landmarks.json`` and ``truth.npz`` to a directory."""
    from PIL import Image

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    paths = {"front": d / "front.png", "profile": d / "profile.png",
             "landmarks": d / "landmarks.json", "truth": d / "truth.npz"}
    Image.fromarray(person.front).save(paths["front"])
    Image.fromarray(person.profile).save(paths["profile"])
    write_landmarks(paths["landmarks"], person.landmarks)
    np.savez(paths["truth"], neutral=person.neutral, visemes=person.visemes,
             info=np.array(json.dumps({"deformation": "festvis.individualize.synthetic."
                                                      "smooth_deformation"})))
    return paths
