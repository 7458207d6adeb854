"""Ambient occlusion of the inside of the mouth, baked once when the head is built.

The renderer has no shadows: every surface facing the key light is lit, the back of the oral
cavity as brightly as the cheek. Light reaches the inside of a mouth only through the lip
opening, so each vertex of the cavity, the teeth and the tongue gets the share of its
hemisphere (cosine-weighted, as diffuse light arrives) from which a ray leaves the mouth
without hitting the head: the ambient occlusion (AO), 1 in the open, near 0 at the back of the
throat. It is computed on the head with the mouth open as for /a/ (jaw 10 degrees, the lips
15 mm apart), the typical opening in which the inside is seen, and stored in the palette's
texture coordinates (:mod:`texture`), so rendering it costs nothing: the darkening is part of
the colour.

The rays are a fixed set (a Fibonacci spiral over the cosine-weighted hemisphere), so the
bake is deterministic. A small Moller-Trumbore intersector in NumPy tests them against the
triangles of the inside of the mouth and round the lips (about 2,500), in about ten seconds
(once per process: :func:`festvis.model.generic.mesh.build_mesh` keeps it).
"""

from __future__ import annotations

import numpy as np

#: Rays per vertex.
RAYS = 32
#: Occluders besides the mouth's inside: triangles with a vertex this close (cm) to the
#: front of the mouth.
REACH_CM = 3.0
#: Offset (cm) of a ray's origin along the normal, so it does not hit its own triangles.
EPSILON_CM = 0.01


def hemisphere(n: int = RAYS) -> np.ndarray:
    """(n, 3) unit directions about +z, cosine-weighted (Fibonacci spiral on the disc)."""
    k = np.arange(n) + 0.5
    r = np.sqrt(k / n)
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    x, y = r * np.cos(phi), r * np.sin(phi)
    return np.stack([x, y, np.sqrt(np.maximum(0.0, 1.0 - r * r))], axis=1)


def vertex_normals(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) area-weighted unit normals (towards the side the faces are wound to show)."""
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    n = np.zeros_like(v)
    for i in range(3):
        np.add.at(n, faces[:, i], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.maximum(length, 1e-12)


def _frame(n: np.ndarray) -> np.ndarray:
    """(3, 3) rows: two tangents and ``n``."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t = np.cross(n, a)
    t /= np.linalg.norm(t)
    return np.stack([t, np.cross(n, t), n])


def _blocked(origin: np.ndarray, dirs: np.ndarray, v0: np.ndarray, e1: np.ndarray,
             e2: np.ndarray) -> np.ndarray:
    """(R,) whether each ray from ``origin`` along ``dirs`` (R, 3) hits a triangle."""
    h = np.cross(dirs[:, None, :], e2[None])                       # (R, T, 3)
    a = np.einsum("tc,rtc->rt", e1, h)
    ok = np.abs(a) > 1e-12
    f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
    s = origin - v0                                                 # (T, 3)
    u = f * np.einsum("tc,rtc->rt", s, h)
    q = np.cross(s, e1)                                             # (T, 3)
    w = f * (dirs @ q.T)
    t = f * np.einsum("tc,tc->t", e2, q)[None]
    return np.any(ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 1e-6), axis=1)


def ambient_occlusion(v: np.ndarray, faces: np.ndarray, which: np.ndarray,
                      centre: np.ndarray, rays: int = RAYS) -> np.ndarray:
    """AO in 0..1 of the vertices ``which`` (bool (V,)) of the mesh ``v``, ``faces``.

    Occluders are the triangles of ``which`` (the inside of the mouth, all of it) and those
    with a vertex within :data:`REACH_CM` of ``centre`` (the lips and the face round the
    mouth); a ray that misses them all leaves the mouth. Vertices not in ``which`` get 1.
    """
    near = (np.linalg.norm(v - centre, axis=1) < REACH_CM) | which
    tri = faces[near[faces].any(axis=1)]
    v0 = v[tri[:, 0]].astype(np.float32)
    e1 = (v[tri[:, 1]] - v[tri[:, 0]]).astype(np.float32)
    e2 = (v[tri[:, 2]] - v[tri[:, 0]]).astype(np.float32)
    normals = vertex_normals(v, faces)
    local = hemisphere(rays)
    out = np.ones(len(v))
    for i in np.where(which)[0]:
        dirs = (local @ _frame(normals[i])).astype(np.float32)
        origin = (v[i] + EPSILON_CM * normals[i]).astype(np.float32)
        out[i] = 1.0 - _blocked(origin, dirs, v0, e1, e2).mean()
    return out
