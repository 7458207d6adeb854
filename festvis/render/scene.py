"""What a renderer draws: a textured triangle mesh, a camera, lights and a background.

A :class:`Scene` is fixed for a whole video: the triangulation, the texture and its
coordinates, the camera and the lights do not change from frame to frame; only the
vertex positions do (one matrix product from the articulatory parameters). Every
backend takes a :class:`Scene` once and then renders vertex arrays.

Shading is the same in every backend: a metallic-roughness BRDF with metallic 0
(the model pyrender implements), textures decoded from sRGB, lighting in linear
light, output gamma 2.2. Lights are given in camera coordinates (a key light above
and to the left of the camera and a weaker fill from the right by default), so that a
profile view is lit as well as a frontal one.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import UsageError
from ..options import parse_size
from .camera import Camera
from .yuv import PIXEL_FORMATS, frame_shape


@dataclass(frozen=True)
class Light:
    """A directional light.

    Attributes
    ----------
    direction
        The direction the light travels, in camera coordinates (x right, y up, z towards
        the viewer); (0, 0, -1) shines straight along the viewing direction.
    intensity
        Radiance scale (pyrender's ``DirectionalLight.intensity``), linear units.
    color
        Linear RGB in 0..1.
    """

    direction: tuple[float, float, float]
    intensity: float = 3.0
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)


SHADING = ("vertex", "pixel")

DEFAULT_LIGHTS = (
    Light(direction=(0.35, -0.45, -1.0), intensity=3.2),
    Light(direction=(-0.6, -0.1, -1.0), intensity=1.2),
)


@dataclass(frozen=True)
class Scene:
    """A textured mesh seen by a camera, fixed for a whole sequence of frames.

    Attributes
    ----------
    faces
        (F, 3) vertex indices of the triangles.
    n_vertices
        V, the number of vertices each frame's positions array has.
    camera
        Where the mesh is seen from (see :mod:`festvis.render.camera`).
    size
        Frame (width, height) in pixels.
    uv
        (V, 2) texture coordinates in 0..1 with v = 0 at the bottom of the image
        (OpenGL/trimesh convention), or ``None`` for an untextured mesh.
    texture
        (H, W, 3) uint8 sRGB image, row 0 at the top, or ``None``.
    base_color
        sRGB colour in 0..1 of an untextured mesh (multiplies the texture otherwise).
    background
        sRGB colour in 0..1 of the empty parts of the frame.
    lights
        Directional lights in camera coordinates.
    ambient
        Linear ambient light level (added as ``albedo * ambient``).
    roughness
        Perceptual roughness in 0.04..1 of the surface (skin: about 0.7).
    samples
        Multisampling: samples per pixel (1 = off). pyrender always uses 4.
    fxaa
        Smooth edges with FXAA, a full-screen post-process (moderngl backend only):
        on a software rasterizer far cheaper than multisampling, a little softer.
    double_sided
        Draw the back faces of triangles too. Off by default: the triangles of a
        closed, consistently wound mesh (counter-clockwise seen from outside, as
        festvis models are) that face away from the camera are hidden anyway, and
        skipping them halves the rasterization work (pyrender culls them too).
    shading
        Where the lighting is computed: ``"vertex"`` (per vertex, interpolated across
        each triangle; the texture is still sampled per pixel) or ``"pixel"`` (per
        pixel, as pyrender always does). On a software renderer per-vertex lighting
        is about twice as fast and on a dense face mesh looks the same.
    pixel_format
        What a frame is: ``"rgb24"`` ((H, W, 3) uint8 RGB, row 0 at the top) or
        ``"yuv420p"`` ((H * 3 // 2, W) uint8, what the H.264 encoder takes; W and H
        even; see :mod:`festvis.render.yuv`).
    fixed_faces
        The first ``fixed_faces`` triangles keep their vertices and normals in every
        frame of the sequence (:func:`fixed_first`): a renderer may draw them once and
        start each frame from that picture (the moderngl backend does, and draws them
        again in a frame where their vertices differ after all). 0: none.
    resting_faces
        The next ``resting_faces`` triangles move only now and then (the lids, when the
        head blinks): a renderer may keep a second picture with them drawn in, for the
        frames in which they are as it shows them. 0: none.
    """

    faces: np.ndarray
    n_vertices: int
    camera: Camera
    size: tuple[int, int] = (640, 480)
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None
    base_color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    lights: tuple[Light, ...] = field(default=DEFAULT_LIGHTS)
    ambient: float = 0.25
    roughness: float = 0.7
    samples: int = 4
    shading: str = "vertex"
    double_sided: bool = False
    fxaa: bool = False
    pixel_format: str = "rgb24"
    fixed_faces: int = 0
    resting_faces: int = 0

    def __post_init__(self) -> None:
        faces = np.ascontiguousarray(self.faces, dtype=np.int32)
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
            raise UsageError(f"faces must be a non-empty (F, 3) array, got shape {faces.shape}")
        if min(self.fixed_faces, self.resting_faces) < 0 or \
                self.fixed_faces + self.resting_faces > len(faces):
            raise UsageError(f"fixed_faces and resting_faces must be at least 0 and together "
                             f"at most {len(faces)}, got {self.fixed_faces} and "
                             f"{self.resting_faces}")
        if faces.min() < 0 or faces.max() >= self.n_vertices:
            raise UsageError(f"faces index vertices outside 0..{self.n_vertices - 1}")
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "size", parse_size(tuple(int(n) for n in self.size), "size"))
        if (self.uv is None) != (self.texture is None):
            raise UsageError("a textured scene needs both uv coordinates and a texture image")
        if self.uv is not None:
            uv = np.ascontiguousarray(self.uv, dtype=np.float32)
            if uv.shape != (self.n_vertices, 2):
                raise UsageError(f"uv must have shape ({self.n_vertices}, 2), got {uv.shape}")
            texture = np.asarray(self.texture)
            if texture.ndim == 2:
                texture = np.repeat(texture[:, :, None], 3, axis=2)
            if texture.ndim != 3 or texture.shape[2] not in (3, 4) or texture.dtype != np.uint8:
                raise UsageError("texture must be an (H, W, 3) uint8 image")
            object.__setattr__(self, "uv", uv)
            object.__setattr__(self, "texture", np.ascontiguousarray(texture[:, :, :3]))
        if self.shading not in SHADING:
            raise UsageError(f"shading must be one of {', '.join(SHADING)}, got {self.shading!r}")
        if self.pixel_format not in PIXEL_FORMATS:
            raise UsageError(f"pixel_format must be one of {', '.join(PIXEL_FORMATS)}, "
                             f"got {self.pixel_format!r}")
        if self.pixel_format == "yuv420p" and (self.size[0] % 2 or self.size[1] % 2):
            raise UsageError(f"a yuv420p frame needs an even width and height, got "
                             f"{self.size[0]}x{self.size[1]}")
        if not 1 <= self.samples <= 16:
            raise UsageError(f"samples must be between 1 and 16, got {self.samples}")

    @property
    def frame_shape(self) -> tuple[int, ...]:
        """The array shape of one rendered frame (see :attr:`pixel_format`)."""
        return frame_shape(self.size, self.pixel_format)

    @property
    def aspect(self) -> float:
        """Width over height."""
        return self.size[0] / self.size[1]

    def world_lights(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Return each light as (unit direction of travel in world coordinates, radiance RGB)."""
        right, up, back = self.camera.axes()
        out = []
        for light in self.lights:
            d = np.asarray(light.direction, dtype=float)
            world = d[0] * right + d[1] * up + d[2] * back
            world /= np.linalg.norm(world)
            out.append((world, np.asarray(light.color, dtype=float) * light.intensity))
        return out

    def check_vertices(self, vertices: np.ndarray) -> np.ndarray:
        """Return ``vertices`` as a C-contiguous (V, 3) float32 array, or raise UsageError."""
        v = np.ascontiguousarray(vertices, dtype=np.float32)
        if v.shape != (self.n_vertices, 3):
            raise UsageError(f"vertices must have shape ({self.n_vertices}, 3), got {v.shape}")
        return v


class VertexNormals:
    """Smooth per-vertex normals of a fixed triangulation, recomputed for each frame.

    The face-to-vertex incidence is built once as a sparse matrix, so one frame's
    normals are a cross product per face and one sparse matrix product: area-weighted
    averages of the adjacent face normals, normalized.
    """

    def __init__(self, faces: np.ndarray, n_vertices: int) -> None:
        from scipy import sparse

        faces = np.asarray(faces, dtype=np.int64)
        n_faces = len(faces)
        rows = faces.reshape(-1)
        cols = np.repeat(np.arange(n_faces), 3)
        self._faces = faces
        self._incidence = sparse.csr_matrix(
            (np.ones(len(rows), dtype=np.float32), (rows, cols)), shape=(n_vertices, n_faces))

    def __call__(self, vertices: np.ndarray) -> np.ndarray:
        """Return (V, 3) float32 unit normals for (V, 3) ``vertices`` (zero for lone vertices)."""
        v = np.asarray(vertices, dtype=np.float32)
        f = self._faces
        face_normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        normals = self._incidence @ face_normals
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        np.divide(normals, length, out=normals, where=length > 0)
        return np.ascontiguousarray(normals, dtype=np.float32)


class LinearMeshNormals:
    """Vertex normals of a mesh whose vertices are linear in a few parameters.

    For ``v(alpha) = mean + sum_k alpha_k basis_k`` (the articulatory model's render
    mesh) a face's unnormalized normal ``(v1 - v0) x (v2 - v0)`` is a quadratic form
    in ``a = (1, alpha)``, and so is the area-weighted vertex normal. Its coefficients
    are computed once; a frame's normals are then one matrix-vector product (exactly
    the normals :class:`VertexNormals` computes from the vertices, at a fraction of
    the cost).

    Parameters
    ----------
    faces
        (F, 3) triangles.
    mean
        (V, 3) vertices at alpha = 0, cm.
    basis
        (K, V, 3) vertex displacement per unit of each parameter, cm.
    """

    def __init__(self, faces: np.ndarray, mean: np.ndarray, basis: np.ndarray) -> None:
        from scipy import sparse

        faces = np.asarray(faces, dtype=np.int64)
        comps = np.concatenate([np.asarray(mean, float)[None], np.asarray(basis, float)])
        n_comp, n_vertices = comps.shape[:2]
        e1 = comps[:, faces[:, 1]] - comps[:, faces[:, 0]]  # (K+1, F, 3)
        e2 = comps[:, faces[:, 2]] - comps[:, faces[:, 0]]
        rows = faces.reshape(-1)
        cols = np.repeat(np.arange(len(faces)), 3)
        incidence = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)),
                                      shape=(n_vertices, len(faces)))
        self._pairs = [(i, j) for i in range(n_comp) for j in range(i, n_comp)]
        coef = np.empty((len(self._pairs), n_vertices * 3))
        for p, (i, j) in enumerate(self._pairs):
            c = np.cross(e1[i], e2[j])
            if i != j:
                c += np.cross(e1[j], e2[i])
            coef[p] = (incidence @ c).reshape(-1)
        # (pairs, 3V) float32: a frame is one vector-matrix product. Round-off residues
        # would become subnormal floats, which slow the product down tenfold: zero them.
        coef[np.abs(coef) < 1e-9 * max(np.abs(coef).max(), 1e-30)] = 0.0
        self._coef = np.ascontiguousarray(coef, dtype=np.float32)
        #: the rows of ``_coef`` of the pairs last used (a neutral tongue's channels and
        #: the lids between blinks are at 0, a frame's normals then read a third of the
        #: 4.8 MB of the bundled head's coefficients; kept while the set stays the same)
        self._used: tuple[bytes, np.ndarray | None] = (b"", None)
        self._i = np.array([i for i, _ in self._pairs])
        self._j = np.array([j for _, j in self._pairs])
        self.n_params = n_comp - 1

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_used": (b"", None)}  # a render helper makes its own

    def __call__(self, alpha: np.ndarray) -> np.ndarray:
        """(V, 3) float32 unit normals at parameters ``alpha`` (K,).

        Fewer values than K are the first ones, the rest zero (the six parameters of a
        head whose basis also has its tongue channels: the neutral tongue).
        """
        a = np.concatenate([[1.0], np.asarray(alpha, dtype=float).reshape(-1)])
        if 7 <= len(a) < self.n_params + 1:
            a = np.concatenate([a, np.zeros(self.n_params + 1 - len(a))])
        if len(a) != self.n_params + 1:
            raise UsageError(f"alpha must have {self.n_params} values, got {len(a) - 1}")
        weights = (a[self._i] * a[self._j]).astype(np.float32)
        used = weights != 0
        coef = self._coef
        if not used.all():  # the pairs of a parameter at exactly 0 add nothing
            key = used.tobytes()
            if self._used[0] != key:
                self._used = key, np.ascontiguousarray(coef[used])
            coef, weights = self._used[1], weights[used]
        # einsum, not matmul: a BLAS gemv this small gains nothing from BLAS threads,
        # which on a busy machine wait for cores and stall the frame
        normals = np.einsum("p,pn->n", weights, coef).reshape(-1, 3)
        length = np.sqrt(np.einsum("ij,ij->i", normals, normals))[:, None]
        normals /= np.maximum(length, np.float32(1e-20))  # a lone vertex stays (0, 0, 0)
        return normals


def front_to_back(faces: np.ndarray, vertices: np.ndarray,
                  eye: tuple[float, float, float]) -> np.ndarray:
    """``faces`` (F, 3) reordered nearest first: by the distance from ``eye`` (cm) to
    each triangle's centroid in ``vertices`` (V, 3, cm), ties in their given order.

    With the depth test, the order of the triangles decides nothing drawn (a pixel shows
    the nearest surface whatever was drawn first; only triangles at exactly the same
    depth in a pixel would show the other one), but a fragment behind one already drawn
    fails the test before it is shaded. Drawn nearest first, the bundled head at 640x480
    has 107,582 fragments pass the depth test for its 107,546 covered pixels, against
    121,086 in the model's order (the lips now come before the teeth, tongue and mouth
    behind them): 1.4 M fewer instructions a frame on llvmpipe (callgrind; issue 16).
    """
    faces = np.asarray(faces)
    centroids = np.asarray(vertices, dtype=float)[faces].mean(axis=1)
    distance = np.linalg.norm(centroids - np.asarray(eye, dtype=float), axis=1)
    return faces[np.argsort(distance, kind="stable")]


def fixed_first(faces: np.ndarray, basis: np.ndarray, occasional: np.ndarray | None = None
                ) -> tuple[np.ndarray, int, int]:
    """``faces`` (F, 3) with the triangles that no channel moves first, then those that
    only the ``occasional`` channels move; and the number of each.

    For vertices ``mean + sum_k alpha_k basis_k`` (``basis`` (K, V, 3), with
    ``occasional`` (K2, V, 3) channels that are still most of the time, such as the
    blink), a vertex is fixed where every channel's displacement of it is exactly zero,
    and its normal (the area-weighted normal of its triangles,
    :class:`LinearMeshNormals`) where every vertex of those triangles is; a triangle is
    fixed where its three vertices and their normals are, whatever the parameters. Each
    group keeps its order (nearest first, from :func:`front_to_back`): drawn in this
    order the triangles show the same pixels, and a renderer may draw the fixed ones once
    for a whole video (:attr:`Scene.fixed_faces`, :attr:`Scene.resting_faces`). On the
    bundled head (whose skull and shoulders articulation leaves where they are,
    :attr:`~festvis.model.articulatory.ArticulatoryModel.fixed_vertices`) 4,060 of its
    10,112 triangles are fixed, 3,132 of them also in its blinks.
    """
    faces = np.asarray(faces)
    still = _unmoved(faces, basis)
    fixed = still if occasional is None else still & _unmoved(faces, occasional)
    order = np.concatenate([np.flatnonzero(fixed), np.flatnonzero(still & ~fixed),
                            np.flatnonzero(~still)])
    n_fixed = int(fixed.sum())
    return faces[order], n_fixed, int(still.sum()) - n_fixed


def with_fixed_first(scene: Scene, basis: np.ndarray, occasional: np.ndarray | None = None
                     ) -> Scene:
    """``scene`` with its triangles in :func:`fixed_first`'s order and their counts in
    :attr:`Scene.fixed_faces` and :attr:`Scene.resting_faces`."""
    faces, n_fixed, n_resting = fixed_first(scene.faces, basis, occasional)
    return replace(scene, faces=faces, fixed_faces=n_fixed, resting_faces=n_resting)


def _unmoved(faces: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """(F,) bool: the triangles whose vertices and normals ``basis`` (K, V, 3) leaves."""
    placed = ~np.any(np.asarray(basis) != 0, axis=(0, 2))  # (V,) positions fixed
    lit = np.ones(len(placed), dtype=bool)  # (V,) normals fixed: every triangle around fixed
    np.logical_and.at(lit, faces.reshape(-1), np.repeat(placed[faces].all(axis=1), 3))
    return (placed & lit)[faces].all(axis=1)


def srgb_to_linear(c: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """Convert sRGB components in 0..1 to linear light (the IEC 61966-2-1 curve)."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def parse_color(text: str) -> tuple[float, float, float]:
    """Parse a colour given on the command line to sRGB floats in 0..1.

    Accepts CSS/X11 names (``white``, ``darkslategray``), ``#rgb``/``#rrggbb`` and
    comma-separated components, either 0..255 integers (``"30,30,30"``) or 0..1 floats
    (``"0.1,0.1,0.1"``).
    """
    s = text.strip()
    if "," in s:
        parts = s.split(",")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) == 3:
            if all(0.0 <= v <= 1.0 for v in values) and any("." in p for p in parts):
                return (values[0], values[1], values[2])
            if all(0.0 <= v <= 255.0 for v in values):
                return (values[0] / 255.0, values[1] / 255.0, values[2] / 255.0)
        raise UsageError(f"cannot read colour {text!r}: expected R,G,B in 0..255 or 0..1")
    from PIL import ImageColor

    try:
        rgb = ImageColor.getrgb(s)
    except ValueError:
        raise UsageError(f"unknown colour {text!r}: give a name (white), #rrggbb or R,G,B") \
            from None
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0)
