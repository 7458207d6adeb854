"""The individualized head's texture: from the frontal photo, or cylindrical from both photos.

``frontal``
    The paper's: the frontal photo is the texture and each render vertex's texture
    coordinate is its own position projected into that photo (orthographic, through
    the same scale and origin as the landmarks). The sides of the face, seen at a
    grazing angle in that photo, are stretched; the back of the head repeats the face.
``cylindrical``
    What the paper's conclusion proposes: a texture on a cylinder around the head's
    vertical axis (texture u = angle round the head, v = height), each texel filled by
    blending the frontal and the profile photo, weighted by how squarely the surface
    faces each camera (``max(n_z, 0)^2`` for the front, ``n_x^2`` for the profile). One
    profile photo serves both sides: the head is taken as symmetric, so the far side
    uses the same (z, y) pixels. Triangles that cross the seam at the back get their
    own copies of the vertices there (``vertex_map`` says which vertex each copy is).

Coordinates in cm; texture coordinates 0..1 with v = 0 at the bottom (as the renderer
and the model file expect), texture rows from the top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .landmarks import ScaledLandmarks
from .projections import project

TEXTURE_MODES = ("frontal", "cylindrical")
#: Largest texture side kept from a photo (larger photos are downscaled), pixels.
MAX_TEXTURE = 2048


@dataclass(frozen=True)
class Texture:
    """A texture and the coordinates that map it onto the render mesh.

    Attributes
    ----------
    uv
        (V', 2) texture coordinates, 0..1, v up.
    image
        (H, W, 3) uint8, row 0 at the top.
    faces
        (F, 3) render triangles (re-indexed when vertices were split at a seam).
    vertex_map
        (V',) for each render vertex of the textured mesh, the original vertex it copies.
    """

    uv: np.ndarray
    image: np.ndarray
    faces: np.ndarray
    vertex_map: np.ndarray


def _limit_size(image: np.ndarray, max_side: int = MAX_TEXTURE) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    img = np.ascontiguousarray(img[:, :, :3], dtype=np.uint8)
    h, w = img.shape[:2]
    if max(h, w) <= max_side:
        return img
    from PIL import Image

    k = max_side / max(h, w)
    small = Image.fromarray(img).resize((max(1, round(w * k)), max(1, round(h * k))),
                                        Image.Resampling.LANCZOS)
    return np.asarray(small, dtype=np.uint8)


def frontal_texture(vertices: np.ndarray, faces: np.ndarray, front_photo: np.ndarray,
                    scaled: ScaledLandmarks) -> Texture:
    """The frontal photo as texture; uv = each vertex projected into it (paper section 3)."""
    photo = np.asarray(front_photo)
    h, w = photo.shape[:2]
    px = scaled.to_pixels("front", project(vertices, "front"))
    uv = np.stack([px[:, 0] / w, 1.0 - px[:, 1] / h], axis=1)
    return Texture(uv=np.clip(uv, 0.0, 1.0), image=_limit_size(photo),
                   faces=np.asarray(faces, dtype=np.int32),
                   vertex_map=np.arange(len(vertices)))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (V, 3) of a mesh with counter-clockwise faces."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _sample(photo: np.ndarray, px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear colours (M, 3) float at pixel positions (M, 2) and whether each is inside."""
    from scipy.ndimage import map_coordinates

    h, w = photo.shape[:2]
    inside = (px[:, 0] >= 0) & (px[:, 0] <= w) & (px[:, 1] >= 0) & (px[:, 1] <= h)
    coords = [px[:, 1] - 0.5, px[:, 0] - 0.5]
    out = np.stack([map_coordinates(photo[:, :, c].astype(float), coords, order=1,
                                    mode="nearest") for c in range(3)], axis=1)
    return out, inside


def _rasterize(uv_px: np.ndarray, faces: np.ndarray, size: tuple[int, int]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Texels (row, col) covered by each face and their barycentric coordinates."""
    w, h = size
    rows, cols, face_of, bary = [], [], [], []
    for fi, (a, b, c) in enumerate(faces):
        pa, pb, pc = uv_px[a], uv_px[b], uv_px[c]
        lo = np.floor(np.minimum(np.minimum(pa, pb), pc)).astype(int)
        hi = np.ceil(np.maximum(np.maximum(pa, pb), pc)).astype(int)
        lo = np.maximum(lo, 0)
        hi = np.minimum(hi, [w, h])
        if np.any(hi <= lo):
            continue
        xs, ys = np.meshgrid(np.arange(lo[0], hi[0]) + 0.5, np.arange(lo[1], hi[1]) + 0.5)
        xs, ys = xs.ravel(), ys.ravel()
        d = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1])
        if abs(d) < 1e-12:
            continue
        l1 = ((xs - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (ys - pa[1])) / d
        l2 = ((pb[0] - pa[0]) * (ys - pa[1]) - (xs - pa[0]) * (pb[1] - pa[1])) / d
        l0 = 1.0 - l1 - l2
        ok = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9)
        if not ok.any():
            continue
        cols.append(xs[ok].astype(int))
        rows.append(ys[ok].astype(int))
        face_of.append(np.full(int(ok.sum()), fi))
        bary.append(np.stack([l0[ok], l1[ok], l2[ok]], axis=1))
    if not rows:
        return np.zeros((0, 2), int), np.zeros(0, int), np.zeros((0, 3))
    return (np.stack([np.concatenate(rows), np.concatenate(cols)], axis=1),
            np.concatenate(face_of), np.concatenate(bary))


def cylindrical_texture(vertices: np.ndarray, faces: np.ndarray, front_photo: np.ndarray,
                        profile_photo: np.ndarray, scaled: ScaledLandmarks, *,
                        size: tuple[int, int] = (1024, 1024), sharpness: float = 2.0,
                        ) -> Texture:
    """A cylindrical texture blended from the frontal and the profile photo.

    Parameters
    ----------
    vertices
        (V, 3) render vertices of the individualized neutral head, cm.
    faces
        (F, 3) counter-clockwise render triangles.
    front_photo, profile_photo
        (H, W, 3) uint8 photos.
    scaled
        The landmarks in model units (gives each photo's scale, origin and direction).
    size
        Texture (width, height) in pixels.
    sharpness
        Exponent of the blend weights (higher: sharper transition between the photos).
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    zc = 0.5 * (v[:, 2].min() + v[:, 2].max())
    theta = np.arctan2(v[:, 0], v[:, 2] - zc)  # 0 at the front, +-pi at the back
    # split the faces crossing the seam at the back: copy their vertices at theta < 0
    spans = np.ptp(theta[f], axis=1)
    seam = spans > np.pi
    vertex_map = np.arange(len(v))
    faces_out = f.copy()
    if seam.any():
        need = np.unique(f[seam][theta[f[seam]] < 0])
        copies = len(v) + np.arange(len(need))
        remap = dict(zip(need.tolist(), copies.tolist(), strict=True))
        for fi in np.flatnonzero(seam):
            faces_out[fi] = [remap.get(int(i), int(i)) if theta[i] < 0 else int(i)
                             for i in f[fi]]
        vertex_map = np.concatenate([vertex_map, need])
        theta = np.concatenate([theta, theta[need] + 2 * np.pi])
    pos = v[vertex_map]
    y_lo, y_hi = pos[:, 1].min(), pos[:, 1].max()
    t_lo, t_hi = -np.pi, max(np.pi, float(theta.max()))
    pad_t, pad_y = 0.01 * (t_hi - t_lo), 0.01 * (y_hi - y_lo)
    u = (theta - t_lo + pad_t) / (t_hi - t_lo + 2 * pad_t)
    vv = (pos[:, 1] - y_lo + pad_y) / (y_hi - y_lo + 2 * pad_y)
    uv = np.stack([u, vv], axis=1)
    w, h = size
    uv_px = np.stack([u * w, (1.0 - vv) * h], axis=1)
    texels, face_of, bary = _rasterize(uv_px, faces_out, size)
    normals = vertex_normals(v, f)[vertex_map]
    corners = faces_out[face_of]  # (M, 3)
    p = np.einsum("mk,mkc->mc", bary, pos[corners])
    n = np.einsum("mk,mkc->mc", bary, normals[corners])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    front_rgb, front_in = _sample(np.asarray(front_photo), scaled.to_pixels(
        "front", project(p, "front")))
    prof_rgb, prof_in = _sample(np.asarray(profile_photo), scaled.to_pixels(
        "profile", project(p, "profile")))
    wf = np.clip(n[:, 2], 0.0, 1.0) ** sharpness * front_in
    wp = (np.abs(n[:, 0]) ** sharpness + 1e-3) * prof_in
    total = wf + wp
    rgb = np.where(total[:, None] > 0,
                   (wf[:, None] * front_rgb + wp[:, None] * prof_rgb)
                   / np.maximum(total, 1e-12)[:, None], prof_rgb)
    image = np.zeros((h, w, 3), dtype=float)
    covered = np.zeros((h, w), dtype=bool)
    image[texels[:, 0], texels[:, 1]] = rgb
    covered[texels[:, 0], texels[:, 1]] = True
    if covered.any() and not covered.all():
        from scipy.ndimage import distance_transform_edt

        _, (ri, ci) = distance_transform_edt(~covered, return_indices=True)
        image = image[ri, ci]
    return Texture(uv=uv, image=np.clip(np.rint(image), 0, 255).astype(np.uint8),
                   faces=faces_out.astype(np.int32), vertex_map=vertex_map)
