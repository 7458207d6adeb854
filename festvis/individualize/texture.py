"""The individualized head's texture: from the frontal photo, or cylindrical from both photos.

``frontal``
    The paper's: the frontal photo is the texture and each render vertex's texture
    coordinate is its own position projected into that photo (orthographic, through
    the same scale and origin as the landmarks). The sides of the face, seen at a
    grazing angle in that photo, are stretched.
``cylindrical``
    What the paper's conclusion proposes: a texture on a cylinder around the head's
    vertical axis (texture u = angle round the head, v = height), each texel filled by
    blending the frontal and the profile photo, weighted by how squarely the surface
    faces each camera (``max(n_z, 0)^2`` for the front, ``n_x^2`` for the profile). One
    profile photo serves both sides: the head is taken as symmetric, so the far side
    uses the same (z, y) pixels. Triangles that cross the seam at the back get their
    own copies of the vertices there.

In both modes only the *outer* surface takes its colours from the photos: a triangle
hidden behind another one along the projection (frontal: along z; cylindrical: along
the cylinder's radius) — the teeth, the inside of the mouth, the eyeballs behind the
lids, and in frontal mode the back of the head — keeps the base model's texture. The
texture image is an atlas: the photo texture on top, the base texture below; vertices
shared by an outer and a hidden triangle are split (``vertex_map`` says which
original vertex each render vertex copies).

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
#: A triangle more than this far behind the outermost surface is hidden, cm.
HIDDEN_CM = 0.3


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
        (F, 3) render triangles, indices of the V' vertices.
    vertex_map
        (V',) for each render vertex of the textured mesh, the original vertex it copies.
    outer
        (F,) bool: the triangle is textured from the photos (else from the base texture).
    """

    uv: np.ndarray
    image: np.ndarray
    faces: np.ndarray
    vertex_map: np.ndarray
    outer: np.ndarray


def _rgb(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3], dtype=np.uint8)


def _resize(image: np.ndarray, width: int, height: int) -> np.ndarray:
    from PIL import Image

    if image.shape[1] == width and image.shape[0] == height:
        return image
    return np.asarray(Image.fromarray(image).resize((width, height), Image.Resampling.LANCZOS),
                      dtype=np.uint8)


def _limit_size(image: np.ndarray, max_side: int = MAX_TEXTURE) -> np.ndarray:
    img = _rgb(image)
    h, w = img.shape[:2]
    if max(h, w) <= max_side:
        return img
    k = max_side / max(h, w)
    return _resize(img, max(1, round(w * k)), max(1, round(h * k)))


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


def rasterize(coords: np.ndarray, faces: np.ndarray, size: tuple[int, int]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The texels each triangle covers (texel centre inside the triangle or on its edge).

    Parameters
    ----------
    coords
        (V, 2) vertex positions in texel units (x right, y down; texel centres at +0.5).
    faces
        (F, 3) triangles.
    size
        (width, height) of the texel grid.

    Returns
    -------
    texels, face, bary
        (M, 2) (row, column) of each covered texel, (M,) the triangle covering it, and
        (M, 3) its barycentric coordinates there.
    """
    w, h = size
    f = np.asarray(faces, dtype=np.int64)
    pa, pb, pc = (np.asarray(coords, dtype=float)[f[:, k]] for k in range(3))
    lo = np.maximum(np.floor(np.minimum(np.minimum(pa, pb), pc)).astype(np.int64), 0)
    hi = np.minimum(np.ceil(np.maximum(np.maximum(pa, pb), pc)).astype(np.int64), [w, h])
    ext = hi - lo
    det = (pb[:, 0] - pa[:, 0]) * (pc[:, 1] - pa[:, 1]) - (pc[:, 0] - pa[:, 0]) * (
        pb[:, 1] - pa[:, 1])
    live = np.all(ext > 0, axis=1) & (np.abs(det) > 1e-12)
    rows, cols, face_of, bary = [], [], [], []
    # triangles grouped by the size of their bounding box: one array operation per group
    keys = ext[:, 0] * (h + 1) + ext[:, 1]
    for key in np.unique(keys[live]):
        sel = np.flatnonzero(live & (keys == key))
        ex, ey = ext[sel[0]]
        gx, gy = np.meshgrid(np.arange(ex), np.arange(ey))
        xs = lo[sel, 0][:, None] + gx.ravel()[None] + 0.5
        ys = lo[sel, 1][:, None] + gy.ravel()[None] + 0.5
        a, b, c, d = pa[sel], pb[sel], pc[sel], det[sel][:, None]
        l1 = ((xs - a[:, :1]) * (c[:, 1:] - a[:, 1:]) - (c[:, :1] - a[:, :1]) * (ys - a[:, 1:])) / d
        l2 = ((b[:, :1] - a[:, :1]) * (ys - a[:, 1:]) - (xs - a[:, :1]) * (b[:, 1:] - a[:, 1:])) / d
        l0 = 1.0 - l1 - l2
        ok = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9)
        fi, ci = np.nonzero(ok)
        rows.append(ys[fi, ci].astype(np.int64))
        cols.append(xs[fi, ci].astype(np.int64))
        face_of.append(sel[fi])
        bary.append(np.stack([l0[fi, ci], l1[fi, ci], l2[fi, ci]], axis=1))
    if not rows:
        return np.zeros((0, 2), np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    face_all = np.concatenate(face_of)
    order = np.argsort(face_all, kind="stable")
    texels = np.stack([np.concatenate(rows), np.concatenate(cols)], axis=1)[order]
    return texels, face_all[order], np.concatenate(bary)[order]


def outer_faces(coords: np.ndarray, depth: np.ndarray, faces: np.ndarray,
                size: tuple[int, int], hidden: float = HIDDEN_CM) -> np.ndarray:
    """(F,) bool: the triangles not hidden behind others along a projection.

    ``coords`` (V, 2) are the vertices projected to a texel grid of ``size``, ``depth``
    (V,) how far out each lies (larger = nearer the viewer), cm. A triangle is outer
    when its centroid is within ``hidden`` cm of the outermost surface there.
    """
    f = np.asarray(faces, dtype=np.int64)
    w, h = size
    texels, face_of, bary = rasterize(coords, f, size)
    zbuf = np.full((h, w), -np.inf)
    np.maximum.at(zbuf, (texels[:, 0], texels[:, 1]),
                  np.einsum("mk,mk->m", bary, depth[f[face_of]]))
    centroid = coords[f].mean(axis=1)
    col = np.clip(centroid[:, 0].astype(int), 0, w - 1)
    row = np.clip(centroid[:, 1].astype(int), 0, h - 1)
    front = zbuf[row, col]
    return ~np.isfinite(front) | (depth[f].mean(axis=1) >= front - hidden)


def _split(faces: np.ndarray, outer: np.ndarray, n_vertices: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Give the hidden triangles their own copies of vertices they share with outer ones."""
    f = np.asarray(faces, dtype=np.int64).copy()
    used_outer = np.zeros(n_vertices, dtype=bool)
    used_outer[f[outer].ravel()] = True
    inner_vs = np.unique(f[~outer].ravel())
    shared = inner_vs[used_outer[inner_vs]]
    copy_of = np.full(n_vertices, -1)
    copy_of[shared] = n_vertices + np.arange(len(shared))
    inner = f[~outer]
    f[~outer] = np.where(copy_of[inner] >= 0, copy_of[inner], inner)
    return f, np.concatenate([np.arange(n_vertices), shared])


def _atlas(top: np.ndarray, base_texture: np.ndarray) -> tuple[np.ndarray, float]:
    """Stack ``top`` over the base texture (resized to the same width); v of the boundary."""
    top = _rgb(top)
    base = _rgb(base_texture)
    w = top.shape[1]
    hb = max(1, round(base.shape[0] * w / base.shape[1]))
    image = np.concatenate([top, _resize(base, w, hb)], axis=0)
    return image, hb / image.shape[0]


def _compose(faces: np.ndarray, outer: np.ndarray, uv_outer: np.ndarray, base_uv: np.ndarray,
             vertex_map: np.ndarray, top: np.ndarray, base_texture: np.ndarray) -> Texture:
    """Final uv over the atlas: outer vertices in the top part, hidden ones in the base part."""
    image, split = _atlas(top, base_texture)
    uv = np.empty((len(vertex_map), 2))
    is_outer = np.zeros(len(vertex_map), dtype=bool)
    is_outer[faces[outer].ravel()] = True
    uv[is_outer, 0] = uv_outer[is_outer, 0]
    uv[is_outer, 1] = split + np.clip(uv_outer[is_outer, 1], 0.0, 1.0) * (1.0 - split)
    b = base_uv[vertex_map[~is_outer]]
    uv[~is_outer, 0] = b[:, 0]
    uv[~is_outer, 1] = np.clip(b[:, 1], 0.0, 1.0) * split
    uv[:, 0] = np.clip(uv[:, 0], 0.0, 1.0)
    return Texture(uv=uv, image=image, faces=faces.astype(np.int32), vertex_map=vertex_map,
                   outer=outer)


def frontal_texture(vertices: np.ndarray, faces: np.ndarray, front_photo: np.ndarray,
                    scaled: ScaledLandmarks, base_uv: np.ndarray, base_texture: np.ndarray,
                    ) -> Texture:
    """The frontal photo as texture; uv = each vertex projected into it (paper section 3).

    Parameters
    ----------
    vertices
        (V, 3) render vertices of the individualized neutral head, cm.
    faces
        (F, 3) render triangles.
    front_photo
        (H, W, 3) uint8.
    scaled
        The landmarks in model units (the photo's scale and origin).
    base_uv, base_texture
        The base model's texture coordinates (V, 2) and image, for the hidden parts.
    """
    v = np.asarray(vertices, dtype=float)
    photo = _rgb(front_photo)
    h, w = photo.shape[:2]
    px = scaled.to_pixels("front", project(v, "front"))
    k = min(1.0, 512.0 / max(w, h))  # visibility on a coarser grid is enough
    grid = (max(1, round(w * k)), max(1, round(h * k)))
    outer = outer_faces(px * k, v[:, 2], faces, grid)
    f, vertex_map = _split(faces, outer, len(v))
    uv_photo = np.stack([px[:, 0] / w, 1.0 - px[:, 1] / h], axis=1)[vertex_map]
    return _compose(f, outer, uv_photo, base_uv, vertex_map, _limit_size(photo), base_texture)


def _sample(photo: np.ndarray, px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear colours (M, 3) float at pixel positions (M, 2) and whether each is inside."""
    from scipy.ndimage import map_coordinates

    h, w = photo.shape[:2]
    inside = (px[:, 0] >= 0) & (px[:, 0] <= w) & (px[:, 1] >= 0) & (px[:, 1] <= h)
    coords = [px[:, 1] - 0.5, px[:, 0] - 0.5]
    out = np.stack([map_coordinates(photo[:, :, c].astype(float), coords, order=1,
                                    mode="nearest") for c in range(3)], axis=1)
    return out, inside


def _unwrap_seam(f: np.ndarray, outer: np.ndarray, vertex_map: np.ndarray,
                 th: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Give the outer triangles that cross the cylinder's seam their own vertex copies.

    A triangle at the back of the head spans theta = +-pi; its vertices at theta < 0 are
    copied with theta + 2 pi, so in texture space it does not stretch across the image.
    ``f`` is changed in place.

    Returns
    -------
    f, vertex_map, th
        The triangles, the render-vertex index of every texture vertex, and their angles.
    """
    seam = outer & (np.ptp(th[f], axis=1) > np.pi)
    if seam.any():
        idx = f[seam]
        need = np.unique(idx[th[idx] < 0])
        copies = len(vertex_map) + np.arange(len(need))
        lookup = np.full(len(vertex_map), -1)
        lookup[need] = copies
        f[seam] = np.where(th[idx] < 0, lookup[idx], idx)
        vertex_map = np.concatenate([vertex_map, vertex_map[need]])
        th = np.concatenate([th, th[need] + 2 * np.pi])
    return f, vertex_map, th


def _blend_photos(p: np.ndarray, n: np.ndarray, front_photo: np.ndarray,
                  profile_photo: np.ndarray, scaled: ScaledLandmarks,
                  sharpness: float) -> np.ndarray:
    """The colour of surface points ``p`` (cm) with unit normals ``n``, from both photos.

    Each photo is weighted by how squarely the surface faces it (``n_z`` for the front,
    ``|n_x|`` for the profile, to the power ``sharpness``), and only where the point falls
    inside it; a point inside neither takes the profile's (edge) colour.
    """
    front_rgb, front_in = _sample(_rgb(front_photo), scaled.to_pixels(
        "front", project(p, "front")))
    prof_rgb, prof_in = _sample(_rgb(profile_photo), scaled.to_pixels(
        "profile", project(p, "profile")))
    wf = np.clip(n[:, 2], 0.0, 1.0) ** sharpness * front_in
    wp = (np.abs(n[:, 0]) ** sharpness + 1e-3) * prof_in
    total = wf + wp
    return np.where(total[:, None] > 0,
                    (wf[:, None] * front_rgb + wp[:, None] * prof_rgb)
                    / np.maximum(total, 1e-12)[:, None], prof_rgb)


def _paint(texels: np.ndarray, rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """The (h, w, 3) uint8 image of coloured texels, each empty texel given its nearest's.

    Later texels overwrite earlier ones (the caller sorts them outermost last).
    """
    w, h = size
    image = np.zeros((h, w, 3), dtype=float)
    covered = np.zeros((h, w), dtype=bool)
    image[texels[:, 0], texels[:, 1]] = rgb  # later (outer) texels overwrite earlier ones
    covered[texels[:, 0], texels[:, 1]] = True
    if covered.any() and not covered.all():
        from scipy.ndimage import distance_transform_edt

        _, (ri, ci) = distance_transform_edt(~covered, return_indices=True)
        image = image[ri, ci]
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def cylindrical_texture(vertices: np.ndarray, faces: np.ndarray, front_photo: np.ndarray,
                        profile_photo: np.ndarray, scaled: ScaledLandmarks,
                        base_uv: np.ndarray, base_texture: np.ndarray, *,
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
    base_uv, base_texture
        The base model's texture coordinates (V, 2) and image, for the hidden parts.
    size
        (width, height) of the cylindrical part of the texture, pixels.
    sharpness
        Exponent of the blend weights (higher: sharper transition between the photos).
    """
    v = np.asarray(vertices, dtype=float)
    f0 = np.asarray(faces, dtype=np.int64)
    zc = 0.5 * (v[:, 2].min() + v[:, 2].max())
    theta = np.arctan2(v[:, 0], v[:, 2] - zc)  # 0 at the front, +-pi at the back
    radius = np.hypot(v[:, 0], v[:, 2] - zc)
    y_lo, y_hi = v[:, 1].min(), v[:, 1].max()
    w, h = size
    pad_y = 0.01 * (y_hi - y_lo)

    def v_of(y: np.ndarray) -> np.ndarray:
        return (y - y_lo + pad_y) / (y_hi - y_lo + 2 * pad_y)

    # hidden triangles: behind the outermost surface along the cylinder's radius
    spans = np.ptp(theta[f0], axis=1)
    ok = spans <= np.pi  # seam triangles are outer (they are at the back of the head)
    coarse = (512, 512)
    c_px = np.stack([(theta + np.pi) / (2 * np.pi) * coarse[0],
                     (1.0 - v_of(v[:, 1])) * coarse[1]], axis=1)
    outer = np.ones(len(f0), dtype=bool)
    outer[ok] = outer_faces(c_px, radius, f0[ok], coarse)
    f, vertex_map = _split(f0, outer, len(v))
    # outer triangles crossing the seam at the back: copy their vertices at theta < 0
    f, vertex_map, th = _unwrap_seam(f, outer, vertex_map, theta[vertex_map])
    t_hi = max(np.pi, float(th.max()))
    pad_t = 0.005 * (t_hi + np.pi)
    u = (th + np.pi + pad_t) / (t_hi + np.pi + 2 * pad_t)
    vv = v_of(v[vertex_map, 1])
    uv_cyl = np.stack([u, vv], axis=1)
    # colour every texel of the outer surface from the photos
    pos = v[vertex_map]
    uv_px = np.stack([u * w, (1.0 - vv) * h], axis=1)
    texels, face_of, bary = rasterize(uv_px, f[outer], size)
    corners = f[outer][face_of]
    p = np.einsum("mk,mkc->mc", bary, pos[corners])
    # where triangles overlap, the outermost wins
    r = np.hypot(p[:, 0], p[:, 2] - zc)
    order = np.argsort(r, kind="stable")
    texels, corners, bary, p = texels[order], corners[order], bary[order], p[order]
    normals = vertex_normals(v, f0)[vertex_map]
    n = np.einsum("mk,mkc->mc", bary, normals[corners])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    rgb = _blend_photos(p, n, front_photo, profile_photo, scaled, sharpness)
    top = _paint(texels, rgb, size)
    return _compose(f, outer, uv_cyl, base_uv, vertex_map, top, base_texture)
