"""The default renderer: moderngl on a headless EGL context with festvis's own shaders.

Why this one is the default: it keeps the index, texture-coordinate and texture
buffers on the GPU (Mesa's llvmpipe on a CPU-only machine) for the whole video and
uploads only the positions and normals of each frame, then reads the resolved frame
back straight into a NumPy array.

The shaders implement the same metallic-roughness BRDF (metallic 0) as pyrender's,
with the texture filtered as stored and decoded from sRGB in the shader, and gamma-2.2
output; back faces are culled as pyrender does; rasterization, multisampling (4x) and
read-back orientation are the same too, so with per-pixel shading the two backends give
the same frames to within one level (the sRGB decode and the gamma are polynomials here,
:data:`APPROX_GLSL`; the tests compare them).

Options that pyrender lacks, for speed on a software rasterizer: lighting per vertex
(``Scene.shading = "vertex"``), and FXAA (``Scene.fxaa``), two full-screen passes after
the draw that smooth edges at a fraction of the cost of multisampling: the first copies
the frame and marks its edge pixels in a depth buffer, the second blends only there
(llvmpipe's early depth test skips the flat blocks; 640x480, bundled head: 3.5 ms of CPU
a frame against 8 ms for the same pixels in one pass with a branch, which llvmpipe runs
on both sides).

What no parameter moves is drawn once: the scene's fixed triangles
(:attr:`Scene.fixed_faces`, and the lids between blinks, :attr:`Scene.resting_faces`) go
into a picture, colour and depth, that each frame starts from before its moving
triangles are drawn; FXAA and the yuv420p pass then run only around the moving triangles
(:func:`triangle_bands`), since nothing else of the frame changed. The picture is drawn
again whenever its vertices are not those it shows, so every frame is the very bytes of
drawing all the triangles (``tests/test_render_fixed.py``).

The renderers of a process share one EGL context (:func:`shared_context`), and in it
each texture image is uploaded, with its mipmaps, once (:class:`_TextureCache`): on
llvmpipe a fresh context's first mipmap build costs about 0.1 s (the blit shader is
compiled), as much as a few frames, and a batch renders one short video after another
from the same model. Each renderer still has its own buffers, framebuffers and shader
program, makes the context current for every call (under a lock, so renderers on
different threads do not interleave) and sets all the state it draws with, so several
can be used side by side and one renderer's frames do not depend on any other.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
from collections import OrderedDict
from functools import partial

import numpy as np

from ..errors import ToolError
from .base import BaseRenderer
from .scene import Scene, srgb_to_linear

MAX_LIGHTS = 4

LIGHTING_GLSL = """
const float PI = 3.141592653589793;
const float MIN_ROUGHNESS = 0.04;
uniform vec3 cam_pos;
uniform float roughness;
uniform int n_lights;
uniform vec3 light_direction[4];  // towards the light, unit
uniform vec3 light_radiance[4];

// pyrender's metallic-roughness BRDF with metallic 0, split so that
// colour = albedo * diffuse + specular (plus albedo * ambient)
void light_terms(vec3 n, vec3 position, out vec3 diffuse, out vec3 specular) {
    float r = clamp(roughness, MIN_ROUGHNESS, 1.0);
    float k = (r + 1.0) * (r + 1.0) / 8.0;
    float a2 = r * r * r * r;
    vec3 v = normalize(cam_pos - position);
    float nv = clamp(abs(dot(n, v)), 0.001, 1.0);
    float gv = nv / (nv * (1.0 - k) + k);
    diffuse = vec3(0.0);
    specular = vec3(0.0);
    for (int i = 0; i < n_lights; i++) {
        vec3 l = light_direction[i];
        vec3 h = normalize(l + v);
        float nl = clamp(dot(n, l), 0.001, 1.0);
        float nh = clamp(dot(n, h), 0.0, 1.0);
        float vh = clamp(dot(v, h), 0.0, 1.0);
        float m = 1.0 - vh;
        float m2 = m * m;
        float F = MIN_ROUGHNESS + (1.0 - MIN_ROUGHNESS) * m2 * m2 * m;
        float G = gv * nl / (nl * (1.0 - k) + k);
        float denom = nh * nh * (a2 - 1.0) + 1.0;
        float D = a2 / (PI * denom * denom);
        diffuse += nl * light_radiance[i] * ((1.0 - F) * (1.0 - MIN_ROUGHNESS) / PI);
        specular += nl * light_radiance[i] * (F * G * D / (4.0 * nl * nv + 0.001));
    }
}
"""

#: the exact sRGB decode and gamma encoding (pow), which :data:`SURFACE_GLSL` approximates
#: (the tests compare the two)
EXACT_GLSL = """
vec3 encode_gamma(vec3 x) {
    return pow(x, vec3(1.0 / 2.2));
}
vec3 srgb_to_linear(vec3 c) {
    vec3 is_high = step(vec3(0.04045), c);
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), is_high);
}
"""

#: the sRGB decode and gamma encoding as polynomials (output within one level of
#: :data:`EXACT_GLSL`'s, at 1.6 ms less CPU a frame at 640x480)
APPROX_GLSL = """
// the sRGB curve; above 0.04045 ((c + 0.055) / 1.055)^2.4 as a polynomial of degree 6
// (relative error under 1.1e-4; llvmpipe's pow, two polynomials and a few bit tricks a
// channel, cost a tenth of the frame)
vec3 srgb_to_linear(vec3 c) {
    vec3 is_high = step(vec3(0.04045), c);
    vec3 high = ((((((-0.123520444 * c + 0.417065035) * c - 0.630454996) * c + 0.810101133)
                   * c + 0.490762677) * c + 0.0350795701) * c + 0.000857222556);
    return mix(c / 12.92, high, is_high);
}

// x^(1/2.2) for x in 0..1 as a polynomial of degree 5 in x^(1/8) (three square roots;
// error under 5e-6, a thousandth of an output level), instead of pow
vec3 encode_gamma(vec3 x) {
    vec3 r = sqrt(sqrt(sqrt(x)));
    return clamp((((((-0.0677540792 * r + 0.71044539) * r + 0.428682595) * r - 0.082388452)
                   * r + 0.0117304353) * r - 0.000720235304), 0.0, 1.0);
}

"""

SURFACE_GLSL = """
layout(location = 0) out vec4 f_color;
#ifdef COPY_OUT
layout(location = 1) out vec4 f_copy;  // the frame FXAA writes its edges into
#define COPY f_copy = f_color;
#else
#define COPY
#endif
uniform sampler2D base_texture;  // sRGB, filtered as stored (like pyrender), decoded below
uniform bool use_texture;
uniform vec3 base_color;         // linear
uniform vec3 ambient;

""" + APPROX_GLSL + """
vec4 shade(vec2 uv, vec3 diffuse, vec3 specular) {
    vec3 albedo = base_color;
    if (use_texture) {
        albedo *= srgb_to_linear(texture(base_texture, uv).rgb);
    }
    vec3 color = albedo * (ambient + diffuse) + specular;
    return vec4(encode_gamma(clamp(color, 0.0, 1.0)), 1.0);
}
"""

#: shading "pixel": the BRDF per fragment (pyrender's way; the same frames within a level)
PIXEL_SHADERS = ("""
#version 330
uniform mat4 mvp;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
    gl_Position = mvp * vec4(in_position, 1.0);
}
""", "#version 330\n" + LIGHTING_GLSL + SURFACE_GLSL + """
in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
void main() {
    vec3 diffuse, specular;
    light_terms(normalize(v_normal), v_position, diffuse, specular);
    f_color = shade(v_uv, diffuse, specular);
    COPY
}
""")

#: shading "vertex": the BRDF per vertex, interpolated (Gouraud); the texture per fragment
VERTEX_SHADERS = ("#version 330\n" + LIGHTING_GLSL + """
uniform mat4 mvp;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec3 v_diffuse;
out vec3 v_specular;
out vec2 v_uv;
void main() {
    light_terms(normalize(in_normal), in_position, v_diffuse, v_specular);
    v_uv = in_uv;
    gl_Position = mvp * vec4(in_position, 1.0);
}
""", "#version 330\n" + SURFACE_GLSL + """
in vec3 v_diffuse;
in vec3 v_specular;
in vec2 v_uv;
void main() {
    f_color = shade(v_uv, v_diffuse, v_specular);
    COPY
}
""")

#: shading "vertex" under grey lights (each light's radiance as much red as green and blue,
#: as the default lights): the diffuse and specular terms are then grey too and go to the
#: fragments as one float each, four values interpolated per shaded lane instead of eight.
#: The same bytes as :data:`VERTEX_SHADERS` (their three components were one float computed
#: three times over); 1.9 M of 77.3 M instructions a frame less on llvmpipe at 640x480
#: (callgrind; issue 16). Chosen by :func:`shader_key`.
GREY_VERTEX_SHADERS = ("#version 330\n" + LIGHTING_GLSL + """
uniform mat4 mvp;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec2 v_light;  // the grey diffuse and specular terms
out vec2 v_uv;
void main() {
    vec3 diffuse, specular;
    light_terms(normalize(in_normal), in_position, diffuse, specular);
    v_light = vec2(diffuse.x, specular.x);
    v_uv = in_uv;
    gl_Position = mvp * vec4(in_position, 1.0);
}
""", "#version 330\n" + SURFACE_GLSL + """
in vec2 v_light;
in vec2 v_uv;
void main() {
    f_color = shade(v_uv, vec3(v_light.x), vec3(v_light.y));
    COPY
}
""")

SHADERS = {"pixel": PIXEL_SHADERS, "vertex": VERTEX_SHADERS, "vertex-grey": GREY_VERTEX_SHADERS}
#: the same with the exact decode and encoding (pow), for the tests to compare
SHADERS_EXACT = {name: tuple(stage.replace(APPROX_GLSL, EXACT_GLSL) for stage in pair)
                 for name, pair in SHADERS.items()}

#: FXAA (Lottes' fast approximate anti-aliasing, the compact "FXAA 2" form): a full-screen
#: pass that blends along luminance edges; a fraction of the cost of multisampling on a
#: software rasterizer. It runs as two passes over the frame (see :data:`FXAA_MARK` and
#: :data:`FXAA_SMOOTH`), which give the very pixels of the one-pass form at half its cost.
FXAA_VERTEX = """
#version 330
uniform float depth;  // NDC z of the full-screen triangle
out vec2 v_uv;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    v_uv = p;
    gl_Position = vec4(p * 2.0 - 1.0, depth, 1.0);
}
"""

#: the luminance of a pixel's four diagonal neighbours and its own, and their range
FXAA_LUMA_GLSL = """
uniform sampler2D scene;
const vec3 LUMA = vec3(0.299, 0.587, 0.114);
vec3 fxaa_m;
float l_nw, l_ne, l_sw, l_se, l_m, l_min, l_max;
void fxaa_luma() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 hi = textureSize(scene, 0) - 1;
    vec3 nw = texelFetch(scene, clamp(p + ivec2(-1, -1), ivec2(0), hi), 0).rgb;
    vec3 ne = texelFetch(scene, clamp(p + ivec2(1, -1), ivec2(0), hi), 0).rgb;
    vec3 sw = texelFetch(scene, clamp(p + ivec2(-1, 1), ivec2(0), hi), 0).rgb;
    vec3 se = texelFetch(scene, clamp(p + ivec2(1, 1), ivec2(0), hi), 0).rgb;
    fxaa_m = texelFetch(scene, p, 0).rgb;
    l_nw = dot(nw, LUMA); l_ne = dot(ne, LUMA); l_sw = dot(sw, LUMA);
    l_se = dot(se, LUMA); l_m = dot(fxaa_m, LUMA);
    l_min = min(l_m, min(min(l_nw, l_ne), min(l_sw, l_se)));
    l_max = max(l_m, max(max(l_nw, l_ne), max(l_sw, l_se)));
}
"""

#: FXAA, pass 1: every pixel as drawn, and in the depth buffer which pixels lie on an
#: edge (depth 0) and which are flat (depth 1: FXAA leaves them as they are). Five
#: texel fetches a pixel.
FXAA_MARK = FXAA_VERTEX, "#version 330\n" + FXAA_LUMA_GLSL + """
out vec4 f_color;
void main() {
    fxaa_luma();
    f_color = vec4(fxaa_m, 1.0);
    gl_FragDepth = (l_max - l_min < 1.0 / 32.0) ? 1.0 : 0.0;  // flat: no edge to smooth
}
"""

#: FXAA, pass 2: the blend along the edge, drawn at depth 0.5 with the depth test
#: "greater", so only at the edge pixels of pass 1. The depth test comes before the
#: shader (early z), so llvmpipe skips the flat blocks of pixels altogether; in one
#: pass with a branch it ran the blend's four filtered taps on every pixel.
FXAA_SMOOTH = FXAA_VERTEX, "#version 330\n" + FXAA_LUMA_GLSL + """
uniform vec2 inv_size;
in vec2 v_uv;
out vec4 f_color;
const float REDUCE_MIN = 1.0 / 128.0;
const float REDUCE_MUL = 1.0 / 8.0;
const float SPAN_MAX = 8.0;
void main() {
    fxaa_luma();
    vec2 dir = vec2(-((l_nw + l_ne) - (l_sw + l_se)), (l_nw + l_sw) - (l_ne + l_se));
    float reduce = max((l_nw + l_ne + l_sw + l_se) * 0.25 * REDUCE_MUL, REDUCE_MIN);
    float rcp_min = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * rcp_min, vec2(-SPAN_MAX), vec2(SPAN_MAX)) * inv_size;
    vec3 a = 0.5 * (texture(scene, v_uv + dir * (1.0 / 3.0 - 0.5)).rgb
                    + texture(scene, v_uv + dir * (2.0 / 3.0 - 0.5)).rgb);
    vec3 b = a * 0.5 + 0.25 * (texture(scene, v_uv - dir * 0.5).rgb
                               + texture(scene, v_uv + dir * 0.5).rgb);
    float l_b = dot(b, LUMA);
    f_color = vec4((l_b < l_min || l_b > l_max) ? a : b, 1.0);
}
"""


#: RGB to yuv420p (:mod:`festvis.render.yuv`) for the encoder: one pass over the finished
#: frame (a texture, GL rows: row 0 at the bottom) in which each fragment converts a block
#: of 4 x 2 pixels, read once each (a texel fetch costs more than the arithmetic on
#: llvmpipe): their eight lumas into two RGBA8 targets (the block's upper and lower image
#: row) and the Cb and Cr of its two 2x2 blocks into two RG8 targets, all (W/4, H/2). Read
#: back in order, the chroma targets are the Cb and Cr planes as ffmpeg takes them, top row
#: first; the two luma targets are the even and odd rows of the Y plane.
YUV_SHADERS = FXAA_VERTEX, """
#version 330
uniform sampler2D image;
uniform int height;
uniform vec3 y_rgb;
uniform vec3 cb_rgb;
uniform vec3 cr_rgb;
uniform float y_offset;
uniform float c_offset;
layout(location = 0) out vec4 f_y0;
layout(location = 1) out vec4 f_y1;
layout(location = 2) out vec2 f_cb;
layout(location = 3) out vec2 f_cr;
vec3 at(ivec2 p) {
    return texelFetch(image, p, 0).rgb;
}
vec4 luma(vec3 c0, vec3 c1, vec3 c2, vec3 c3) {
    return y_offset + vec4(dot(c0, y_rgb), dot(c1, y_rgb), dot(c2, y_rgb), dot(c3, y_rgb));
}
void main() {
    ivec2 q = ivec2(gl_FragCoord.xy);
    ivec2 p = ivec2(4 * q.x, height - 1 - 2 * q.y);  // image row 2 q.y; row 2 q.y + 1 below
    ivec2 dx = ivec2(1, 0), dy = ivec2(0, 1);
    vec3 a0 = at(p), a1 = at(p + dx), a2 = at(p + 2 * dx), a3 = at(p + 3 * dx);
    vec3 b0 = at(p - dy), b1 = at(p + dx - dy), b2 = at(p + 2 * dx - dy), b3 = at(p + 3 * dx - dy);
    f_y0 = luma(a0, a1, a2, a3);
    f_y1 = luma(b0, b1, b2, b3);
    vec3 c0 = 0.25 * (a0 + a1 + b0 + b1), c1 = 0.25 * (a2 + a3 + b2 + b3);
    f_cb = c_offset + vec2(dot(c0, cb_rgb), dot(c1, cb_rgb));
    f_cr = c_offset + vec2(dot(c0, cr_rgb), dot(c1, cr_rgb));
}
"""


def shader_key(shading: str, radiances: np.ndarray) -> str:
    """The :data:`SHADERS` of ``shading`` under lights of ``radiances`` (N, 3), as the
    shader gets them (float32): ``"vertex-grey"`` for per-vertex shading where every
    light is grey (:data:`GREY_VERTEX_SHADERS`), else ``shading``."""
    grey = bool(np.all(radiances == radiances[:, :1])) if len(radiances) else True
    return "vertex-grey" if shading == "vertex" and grey else shading


#: Rows of a band of :meth:`ModernGLRenderer._fxaa_boxes`.
FXAA_BAND = 32
#: How far (px) FXAA's output at a pixel looks into the drawn frame: the blend's taps lie
#: up to 4 px along the edge (``SPAN_MAX`` 8, times 0.5), filtered bilinearly (1 px more),
#: and the marks look 1 px diagonally; one more for the rasterizer's rounding.
FXAA_REACH = 6


def triangle_bands(x: np.ndarray, y: np.ndarray, faces_by_corner: np.ndarray,
                   size: tuple[int, int], pad: int) -> list[tuple[int, int, int, int]]:
    """Scissor boxes (x, y from the bottom, w, h), one per band of :data:`FXAA_BAND` rows,
    holding every pixel within ``pad`` px of the triangles ``faces_by_corner`` (3, F)
    whose vertices project to ``x``, ``y`` (V,) px (y up) in a frame of ``size``.

    A triangle lies in its bounding box: a band's box reaches from the leftmost to the
    rightmost of the boxes (grown by ``pad``) that reach into its rows. The bands are
    those of every frame, so that two frames' boxes merge band by band
    (:func:`_merge_boxes`). About 0.3 ms for the bundled head's 7,000 moving triangles.
    """
    width, height = size
    xs, ys = x[faces_by_corner], y[faces_by_corner]
    x0, x1 = xs.min(axis=0) - pad, xs.max(axis=0) + pad
    y0, y1 = ys.min(axis=0) - pad, ys.max(axis=0) + pad
    n_bands = -(-height // FXAA_BAND)
    # (a float floor division, and ufunc.at across dtypes, would each cost ten times this)
    b0 = np.clip(np.floor(y0 * (1.0 / FXAA_BAND)), 0, n_bands).astype(np.intp)
    b1 = np.clip(np.floor(y1 * (1.0 / FXAA_BAND)), -1, n_bands - 1).astype(np.intp)
    lo = np.full(n_bands, np.inf, dtype=x0.dtype)
    hi = np.full(n_bands, -np.inf, dtype=x0.dtype)
    for k in range(int((b1 - b0).max(initial=-1)) + 1):  # the k-th band of each triangle
        more = b0 + k <= b1
        np.minimum.at(lo, b0[more] + k, x0[more])
        np.maximum.at(hi, b0[more] + k, x1[more])
    left = np.maximum(0.0, np.floor(lo))
    right = np.minimum(float(width), np.ceil(hi))
    boxes = []
    for b in np.flatnonzero(right > left).tolist():
        top = min(height, (b + 1) * FXAA_BAND)
        boxes.append((int(left[b]), b * FXAA_BAND, int(right[b] - left[b]),
                      top - b * FXAA_BAND))
    return boxes


def _local_corners(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vertices of triangles ``faces`` (F, 3), and the triangles' corners (3, F) as
    indices into those (so that only their vertices need projecting)."""
    vertices, corner = np.unique(faces, return_inverse=True)
    return vertices, np.ascontiguousarray(corner.reshape(faces.shape).T)


def _clip_xyw(points: np.ndarray, mvp: np.ndarray) -> np.ndarray:
    """Clip coordinates x, y and w (N, 3) of ``points`` (N, 3) under the (4, 4) ``mvp``.

    One matrix product (N, 3) x (3, 3): too small for OpenBLAS to hand to its threads,
    where a matrix-vector product of the mesh's vertices is not (its threads would then
    spin on a core the rasterizer and the encoder need).
    """
    rows = mvp[[0, 1, 3]]
    return points @ rows[:, :3].T + rows[:, 3]


def _yuv_box(box: tuple[int, int, int, int], height: int) -> tuple[int, int, int, int]:
    """The scissor box in the yuv420p targets ((W/4, H/2), see :data:`YUV_SHADERS`) of
    the fragments that read any pixel of ``box`` (x, y from the bottom, w, h) of a frame
    ``height`` px high: target row q reads the frame's rows H - 1 - 2q and H - 2 - 2q,
    column c its columns 4c .. 4c + 3."""
    x, y, w, h = box
    q0, q1 = max(0, (height - y - h) // 2), min(height // 2, (height - 1 - y) // 2 + 1)
    c0, c1 = x // 4, (x + w + 3) // 4
    return (c0, q0, c1 - c0, q1 - q0)


#: Pixels that drawing two boxes one above the other as one may add (:func:`_coalesce`):
#: each draw of the passes costs llvmpipe about 58,000 instructions (callgrind), each
#: pixel of them about 40. On the bundled head at 640x480, 15 band boxes become 4, for
#: 6.5 % more pixels and 1.8 M fewer instructions a frame (3,000 to 8,000 alike).
FXAA_MERGE_PX = 4000


def _coalesce(boxes: list, spare: int = FXAA_MERGE_PX) -> list:
    """``boxes`` (x, y, w, h) with those one above the other drawn as one box around
    them where that adds fewer than ``spare`` pixels: the same pixels and at most
    ``spare`` more each, in fewer draws."""
    out: list[list[int]] = []
    area = 0  # of the boxes in the last merged box
    for x, y, w, h in sorted(boxes, key=lambda b: (b[1], b[0])):
        if out:
            x0, y0, x1, y1 = out[-1]
            if y == y1:
                u0, u1 = min(x0, x), max(x1, x + w)
                if (u1 - u0) * (y + h - y0) - area - w * h < spare:
                    out[-1] = [u0, y0, u1, y + h]
                    area += w * h
                    continue
        out.append([x, y, x + w, y + h])
        area = w * h
    return [(x0, y0, x1 - x0, y1 - y0) for x0, y0, x1, y1 in out]


def _merge_boxes(boxes: list, earlier: list) -> list:
    """``boxes`` (x, y, w, h) grown to hold ``earlier``'s too: a box of ``earlier`` with
    the rows of one in ``boxes`` (the same band) widens it, any other is added."""
    rows = {(y, h): (x, x + w) for x, y, w, h in boxes}
    for x, y, w, h in earlier:
        x0, x1 = rows.get((y, h), (x, x + w))
        rows[y, h] = (min(x0, x), max(x1, x + w))
    return [(x0, y, x1 - x0, h) for (y, h), (x0, x1) in rows.items()]


def create_context():
    """Create a standalone headless moderngl context through EGL.

    Raises
    ------
    ToolError
        If moderngl or an EGL-capable OpenGL 3.3 driver is missing.
    """
    try:
        import moderngl
    except ImportError as exc:  # pragma: no cover - moderngl is a core dependency
        raise ToolError(f"moderngl is not installed ({exc})") from None
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")
    except Exception as exc:
        raise ToolError(
            f"cannot create a headless OpenGL context through EGL ({exc}); on Debian/Ubuntu "
            "install libegl1 libegl-mesa0 libgl1-mesa-dri") from None


#: The process's shared context: (pid, context, texture cache); see :func:`shared_context`.
_SHARED: tuple[int, object, _TextureCache] | None = None
#: Contexts that became invalid (see :func:`forget_shared_context`): never used again.
_INHERITED: list = []
#: Serializes the use of the shared context (a GL context is current in one thread only).
GL_LOCK = threading.RLock()


class _TextureCache:
    """The texture images uploaded to one context, with their mipmaps, by content.

    A renderer :meth:`acquire` s the texture of its image (uploaded and mipmapped on the
    first request) and :meth:`release` s it when it closes. Keyed on the image's size
    and SHA-256 digest (about 3 ms for a 1024x1024 image), so an image changed in place
    is a new texture, never a stale one. Textures no renderer uses are kept, the most
    recently used :attr:`keep` of them, for the next renderer.
    """

    keep = 4

    def __init__(self, ctx) -> None:
        self._ctx = ctx
        self._entries: OrderedDict[tuple, list] = OrderedDict()  # key -> [texture, users]

    def acquire(self, image: np.ndarray) -> tuple[tuple, object]:
        """Return (key, texture) for an (H, W, 3) uint8 image, GL row order (v = 0 first)."""
        import moderngl

        image = np.ascontiguousarray(image, dtype=np.uint8)
        key = (image.shape, hashlib.sha256(memoryview(image).cast("B")).digest())
        entry = self._entries.get(key)
        if entry is None:
            th, tw = image.shape[:2]
            # stored as RGBA (alpha unused): llvmpipe samples 4-byte texels on its fast
            # path, 3-byte ones not (the same frames, 0.2 ms less a frame at 640x480)
            rgba = np.dstack([image, np.full((th, tw), 255, dtype=np.uint8)])
            tex = self._ctx.texture((tw, th), 4, rgba.tobytes(), alignment=1)
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            entry = self._entries[key] = [tex, 0]
        self._entries.move_to_end(key)
        entry[1] += 1
        return key, entry[0]

    def release(self, key: tuple) -> None:
        """A renderer no longer uses the texture ``key``; drop unused ones beyond :attr:`keep`."""
        entry = self._entries.get(key)
        if entry is not None:
            entry[1] = max(0, entry[1] - 1)
        unused = [k for k, (_, users) in self._entries.items() if users == 0]
        for k in unused[:max(0, len(unused) - self.keep)]:  # the least recently used first
            tex, _ = self._entries.pop(k)
            with contextlib.suppress(Exception):
                tex.release()


def shared_context():
    """The process's moderngl context and its texture cache, made on first use.

    A child made with ``fork`` never touches its parent's context (a new one is made;
    Mesa itself does not support going on with OpenGL after a fork, which is why the
    batch runner spawns its workers).

    Raises
    ------
    ToolError
        If moderngl or an EGL-capable OpenGL 3.3 driver is missing.
    """
    global _SHARED
    with GL_LOCK:
        if _SHARED is not None and _SHARED[0] != os.getpid():
            forget_shared_context()
        if _SHARED is None:
            ctx = create_context()
            _SHARED = (os.getpid(), ctx, _TextureCache(ctx))
        return _SHARED[1], _SHARED[2]


def forget_shared_context() -> None:
    """Drop the shared context without touching it; the next renderer makes a new one.

    For when the context is no longer valid: after a fork, or after another EGL client
    in the process terminated the EGL display (pyrender's renderer does when it is
    deleted, which also ends any moderngl renderer alive at that moment, as it did before
    the context was shared). Its objects are kept referenced but never used or released:
    a dead context cannot release them.
    """
    global _SHARED
    with GL_LOCK:
        if _SHARED is not None:
            _INHERITED.append(_SHARED)
            _SHARED = None


class ModernGLRenderer(BaseRenderer):
    """Render a :class:`Scene` with moderngl (see the module docstring)."""

    name = "moderngl"
    #: With FXAA, whether the draw writes every pixel into FXAA's output as well (a
    #: second colour target) rather than the mark pass writing it in the boxes of this
    #: frame and the one before (:meth:`_fxaa`). The second target costs each drawn
    #: pixel a store and the frame a clear: 5.8 M instructions a frame on the bundled
    #: head at 640x480, the marks' colour 3.9 M (callgrind; issue 16).
    FXAA_COPY_OUT = False
    #: Whether the fixed triangles of a scene (:attr:`Scene.fixed_faces`) are drawn once,
    #: into a picture that each frame starts from (:meth:`_start_from_fixed`).
    FIXED_LAYER = True

    @classmethod
    def native_formats(cls, size: tuple[int, int]) -> tuple[str, ...]:
        """RGB, and yuv420p on the GPU where the width is a multiple of 4 (the conversion
        takes 4 x 2 pixels a fragment) and the height even."""
        return ("rgb24", "yuv420p") if size[0] % 4 == 0 and size[1] % 2 == 0 else ("rgb24",)

    def __init__(self, scene: Scene) -> None:
        super().__init__(scene)

        self._ctx, self._textures = shared_context()
        self._texture_key = None
        # several renderers may live side by side: each call makes the context current
        with GL_LOCK, self._ctx:
            self._setup(scene)
        self._made_as = self._settings()

    def _settings(self) -> tuple[bool, bool]:
        """The class settings the renderer was made with (a benchmark or test turns them
        off for the renderers it makes)."""
        return (type(self).FIXED_LAYER, type(self).FXAA_COPY_OUT)

    def can_go_on(self) -> bool:
        """Yes while open on this process's live context and with the settings it was
        made with: a frame is the same pixels whatever frames came before (every picture,
        box and converted target it starts from is checked against the vertices it gets),
        so the next video may follow."""
        with GL_LOCK:
            return (not self._closed and _SHARED is not None and _SHARED[0] == os.getpid()
                    and self._ctx is _SHARED[1] and self._made_as == self._settings())

    def _setup(self, scene: Scene) -> None:
        """Make the frame targets, the shader program and the mesh buffers of ``scene``.

        Called once, with the context current; the GL objects are made in this order.
        """
        samples = min(scene.samples, max(1, self._ctx.max_samples))
        self.samples = samples
        # every renderbuffer made here, released with the renderer (the context outlives it)
        self._buffers: list = []
        self._setup_targets(scene, samples)
        self._setup_program(scene)
        self._setup_mesh(scene)
        # yuv420p on the GPU (at other sizes BaseRenderer converts the RGB frames)
        self._yuv = self._setup_yuv(scene) if self._final_tex is not None else None
        #: boxes (x, y, w, h) holding every pixel of the finished frame that changed
        #: since the frame before, or None (any may have); whether the yuv420p targets
        #: hold the frame before, converted
        self._changed: list[tuple[int, int, int, int]] | None = None
        self._converted = False

    def _renderbuffer(self, size: tuple[int, int], depth: bool = False, **kw):
        """A colour (RGBA) or depth renderbuffer of ``size``, kept for release."""
        ctx = self._ctx
        make = ctx.depth_renderbuffer if depth else ctx.renderbuffer
        buf = make(size, **kw) if depth else make(size, 4, **kw)
        self._buffers.append(buf)
        return buf

    def _setup_targets(self, scene: Scene, samples: int) -> None:
        """The framebuffers: draw target -> (MSAA resolve) -> (FXAA pass) -> read back."""
        import moderngl

        ctx = self._ctx
        width, height = scene.size
        size = (width, height)
        renderbuffer = partial(self._renderbuffer, size)
        #: the finished frame as a texture, for the yuv420p pass to read (else None)
        self._final_tex = None
        if scene.pixel_format == "yuv420p" and "yuv420p" in self.native_formats(size):
            self._final_tex = ctx.texture(size, 4)
            self._buffers.append(self._final_tex)
        final = self._final_tex or renderbuffer()
        if scene.fxaa:
            self._scene_tex = ctx.texture(size, 4)
            self._scene_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._scene_tex.repeat_x = self._scene_tex.repeat_y = False
            single = [self._scene_tex]
        else:
            self._scene_tex = None
            single = [final]
        #: the draw writes every pixel into FXAA's output as well (a second colour
        #: target), so that FXAA need only mark and blend the edges: no copy of the frame
        self._copy_out = scene.fxaa and samples == 1 and self.FXAA_COPY_OUT
        self._mark_fbo = None
        if samples > 1:
            self._draw_fbo = ctx.framebuffer(
                color_attachments=[renderbuffer(samples=samples)],
                depth_attachment=renderbuffer(depth=True, samples=samples))
            self._single_fbo = ctx.framebuffer(color_attachments=single)
        else:
            self._draw_fbo = ctx.framebuffer(
                color_attachments=single + ([final] if self._copy_out else []),
                depth_attachment=renderbuffer(depth=True))
            self._single_fbo = self._draw_fbo
        if scene.fxaa:
            self._fxaa_mark, self._fxaa_smooth = (
                self._fxaa_pass(shaders, depth, width, height)
                for shaders, depth in ((FXAA_MARK, 0.0), (FXAA_SMOOTH, 0.0)))
            marks = renderbuffer(depth=True)
            self._read_fbo = ctx.framebuffer(color_attachments=[final], depth_attachment=marks)
            self._read_fbo.use()
            ctx.clear(*(float(c) for c in scene.background), 1.0, depth=1.0)
            if self._copy_out:  # pass 1's marks alone: its colour has nowhere to go
                self._mark_fbo = ctx.framebuffer(depth_attachment=marks)
            #: this frame's FXAA boxes: outside them the output shows the background
            self._fxaa_shown: list[tuple[int, int, int, int]] = []
        else:
            self._fxaa_mark = self._fxaa_smooth = None
            self._read_fbo = self._single_fbo

    def _setup_yuv(self, scene: Scene) -> tuple:
        """The yuv420p pass (:data:`YUV_SHADERS`): its vertex array and framebuffer, and
        the buffer the even and odd rows of the Y plane are read into."""
        from .yuv import C_OFFSET, CB_RGB, CR_RGB, Y_OFFSET, Y_RGB

        ctx = self._ctx
        width, height = scene.size
        prog = ctx.program(vertex_shader=YUV_SHADERS[0], fragment_shader=YUV_SHADERS[1])
        values = {"image": 2, "height": height, "depth": 0.0, "y_rgb": tuple(Y_RGB),
                  "cb_rgb": tuple(CB_RGB), "cr_rgb": tuple(CR_RGB),
                  "y_offset": Y_OFFSET / 255.0, "c_offset": C_OFFSET / 255.0}
        for name, value in values.items():
            self._set(prog, name, value)
        size = (width // 4, height // 2)
        targets = [ctx.texture(size, 4), ctx.texture(size, 4), ctx.texture(size, 2),
                   ctx.texture(size, 2)]
        fbo = ctx.framebuffer(color_attachments=targets)
        self._buffers.extend([prog, *targets, fbo])
        rows = np.empty((2, height // 2, width), dtype=np.uint8)
        return ctx.vertex_array(prog, []), fbo, rows

    def _fxaa_pass(self, shaders: tuple[str, str], depth: float, width: int, height: int):
        """(program, vertex array) of one FXAA pass: a full-screen triangle at NDC ``depth``."""
        prog = self._ctx.program(vertex_shader=shaders[0], fragment_shader=shaders[1])
        self._set(prog, "inv_size", (1.0 / width, 1.0 / height))
        self._set(prog, "scene", 1)
        self._set(prog, "depth", depth)
        return prog, self._ctx.vertex_array(prog, [])

    def _setup_program(self, scene: Scene) -> None:
        """The shading program and its per-scene uniforms: camera, material, lights."""
        lights = scene.world_lights()[:MAX_LIGHTS]
        dirs = np.zeros((MAX_LIGHTS, 3), "f4")
        rads = np.zeros((MAX_LIGHTS, 3), "f4")
        for i, (d, rad) in enumerate(lights):
            dirs[i], rads[i] = -d, rad
        vertex_shader, fragment_shader = SHADERS[shader_key(scene.shading, rads)]
        if self._copy_out:  # a second output: the frame into FXAA's target too
            fragment_shader = fragment_shader.replace("#version 330\n",
                                                      "#version 330\n#define COPY_OUT\n", 1)
        prog = self._prog = self._ctx.program(vertex_shader=vertex_shader,
                                               fragment_shader=fragment_shader)
        cam = scene.camera
        mvp = cam.projection_matrix(scene.aspect) @ cam.view_matrix()
        self._mvp = mvp.astype(np.float32)
        prog["mvp"].write(mvp.T.astype("f4").tobytes())
        self._set(prog, "cam_pos", tuple(float(c) for c in cam.eye))
        self._set(prog, "base_color", tuple(float(c) for c in srgb_to_linear(scene.base_color)))
        self._set(prog, "ambient", (scene.ambient,) * 3)
        self._set(prog, "roughness", float(scene.roughness))
        self._set(prog, "n_lights", len(lights))
        if lights and "light_direction" in prog:
            prog["light_direction"].write(dirs.tobytes())
            prog["light_radiance"].write(rads.tobytes())

    def _setup_mesh(self, scene: Scene) -> None:
        """The vertex, normal, index (and uv, texture) buffers, the vertex array, readback."""
        ctx, prog = self._ctx, self._prog
        width, height = scene.size
        n = scene.n_vertices
        self._vbo_pos = ctx.buffer(reserve=n * 12)
        self._vbo_nrm = ctx.buffer(reserve=n * 12)
        # the fixed and resting triangles (Scene.fixed_faces) have vertex arrays of their own
        still = scene.fixed_faces + scene.resting_faces
        n_fixed = scene.fixed_faces if (self.FIXED_LAYER and self.samples == 1
                                        and not self._copy_out
                                        and still < len(scene.faces)) else 0
        self._ibo = ctx.buffer(scene.faces[still if n_fixed else 0:].astype("i4").tobytes())
        content = [(self._vbo_pos, "3f", "in_position"), (self._vbo_nrm, "3f", "in_normal")]
        textured = scene.texture is not None
        self._set(prog, "use_texture", textured)
        self._texture = None
        if textured:
            self._vbo_uv = ctx.buffer(scene.uv.astype("f4").tobytes())
            content.append((self._vbo_uv, "2f", "in_uv"))
            # GL rows start at v = 0; uploaded and mipmapped once per process and image
            self._texture_key, self._texture = self._textures.acquire(scene.texture[::-1])
            self._set(prog, "base_texture", 0)
        content = [c for c in content if c[2] in prog]
        self._vao = ctx.vertex_array(prog, content, index_buffer=self._ibo, index_element_size=4)
        self._frame_bytes = width * height * 3
        self._faces_by_corner = np.ascontiguousarray(np.asarray(scene.faces, dtype=np.intp).T)
        self._readback = np.empty((height, width, 3), dtype=np.uint8)
        self._bg = tuple(float(c) for c in scene.background)
        self._setup_fixed(scene, content, n_fixed)

    def _setup_fixed(self, scene: Scene, content: list, n_fixed: int) -> None:
        """The pictures of the first ``n_fixed`` triangles and of those with the resting
        ones (:meth:`_start_from_fixed`): framebuffers and vertex arrays, and the
        vertices of the moving triangles."""
        self._vao_fixed = self._vao_resting = None
        if not n_fixed:
            return
        ctx = self._ctx
        faces = np.asarray(scene.faces)
        n_resting = scene.resting_faces

        def picture(part: np.ndarray):
            ibo = ctx.buffer(part.astype("i4").tobytes())
            vao = ctx.vertex_array(self._prog, content, index_buffer=ibo, index_element_size=4)
            self._buffers.extend([ibo, vao])
            return vao, self._picture_framebuffer(scene.size)

        self._vao_fixed, self._fixed_fbo = picture(faces[:n_fixed])
        #: the fixed triangles' vertices, and (positions, normals) of theirs the picture shows
        self._fixed_vertices = np.unique(faces[:n_fixed])
        self._fixed_held: tuple[np.ndarray, np.ndarray] | None = None
        if n_resting:
            resting = faces[n_fixed:n_fixed + n_resting]
            self._vao_resting, self._resting_fbo = picture(resting)
            self._resting_vertices, self._resting_by_corner = _local_corners(resting)
            #: the resting triangles' vertex data the second picture shows and that of
            #: the last frame, their positions in the frame before, whether they moved
            #: since, and for how many frames in a row they have not
            self._resting_held: tuple[np.ndarray, np.ndarray] | None = None
            self._resting_last: tuple[np.ndarray, np.ndarray] | None = None
            self._resting_before: np.ndarray | None = None
            self._resting_moved = True
            self._resting_still = 0
        self._moving_vertices, self._moving_by_corner = _local_corners(
            faces[n_fixed + n_resting:])
        #: the moving triangles' boxes of the last frame; whether this frame's picture of
        #: the fixed triangles was drawn anew (then anything in the frame may have changed)
        self._moving_shown: list[tuple[int, int, int, int]] = []
        self._redrawn = False

    def _picture_framebuffer(self, size: tuple[int, int]):
        """A framebuffer of a colour and a depth renderbuffer of ``size``, kept for release:
        where a picture of fixed triangles is drawn, to be copied into each frame."""
        fbo = self._ctx.framebuffer(color_attachments=[self._renderbuffer(size)],
                                    depth_attachment=self._renderbuffer(size, depth=True))
        self._buffers.append(fbo)
        return fbo

    @staticmethod
    def _set(prog, name: str, value) -> None:
        if name in prog:  # the GLSL compiler drops unused uniforms
            prog[name].value = value

    def _render(self, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
        with GL_LOCK, self._ctx:
            return self._draw(vertices, normals)

    def _draw(self, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
        ctx = self._ctx
        self._vbo_pos.write(vertices)
        self._vbo_nrm.write(normals)
        self._draw_fbo.use()
        ctx.enable(ctx.DEPTH_TEST)
        if self.scene.double_sided:
            ctx.disable(ctx.CULL_FACE)
        else:
            ctx.enable(ctx.CULL_FACE)
        if self._texture is not None:
            self._texture.use(0)
        if self._vao_fixed is None:
            self._clear()
        else:
            self._start_from_fixed(vertices, normals)
        self._draw_mesh()
        if self._draw_fbo is not self._single_fbo:
            ctx.copy_framebuffer(self._single_fbo, self._draw_fbo)  # MSAA resolve
        if self._fxaa_mark is not None:
            self._fxaa(vertices)
        elif self._vao_fixed is not None:
            self._changed = self._moving_changed(vertices, 1)  # for _read_yuv
        return self._read()

    def _start_from_fixed(self, vertices: np.ndarray, normals: np.ndarray) -> None:
        """Begin the frame with the picture of the fixed triangles (colour and depth), into
        which the others are then drawn: the same pixels as drawing them all in order.

        The picture is drawn at the first frame, and again in any frame whose fixed
        vertices or normals are not those it shows (so that it is right whatever vertices
        come); copying it costs 0.1 ms at 640x480, less than clearing the frame. The
        resting triangles (:attr:`Scene.resting_faces`: the lids) have a second picture,
        the first with them drawn in, used while they are as it shows them (the lids open,
        between blinks); otherwise they are drawn over the first picture, and once they
        have kept still for two frames in a row the second picture is drawn anew with
        them as they are then (a blink that holds the lids closed for two frames does
        not redraw it).
        """
        idx = self._fixed_vertices
        held = self._fixed_held
        if not _same(held, (vertices[idx], normals[idx])):
            self._fixed_fbo.use()
            self._clear()
            self._vao_fixed.render()
            self._fixed_held = (vertices[idx], normals[idx])
            self._redrawn = True
            self._resting_held = None
        start = self._fixed_fbo
        if self._vao_resting is not None:
            ridx = self._resting_vertices
            now = (vertices[ridx], normals[ridx])
            last = self._resting_last
            self._resting_moved = last is None or not _same(now, last)
            self._resting_still = 0 if self._resting_moved else self._resting_still + 1
            self._resting_before = None if last is None else last[0]
            self._resting_last = now
            held = self._resting_held
            if _same(held, now):
                start = self._resting_fbo
            elif held is None or self._resting_still >= 2:
                self._ctx.copy_framebuffer(self._resting_fbo, self._fixed_fbo)
                self._resting_fbo.use()
                self._vao_resting.render()
                self._resting_held = now
                start = self._resting_fbo
        self._ctx.copy_framebuffer(self._draw_fbo, start)
        self._draw_fbo.use()
        if start is self._fixed_fbo and self._vao_resting is not None:
            self._vao_resting.render()  # moving now: drawn before the moving triangles

    def _moving_changed(self, vertices: np.ndarray, pad: int
                        ) -> list[tuple[int, int, int, int]] | None:
        """Boxes holding every pixel within ``pad`` px of the moving triangles, in this
        frame and in the one before (and of the resting ones, where they moved since):
        elsewhere the drawn frame shows what it did then. None after the fixed picture
        was drawn anew (anything may have changed)."""
        boxes = self._bands(vertices[self._moving_vertices], self._moving_by_corner, pad)
        changed = None if self._redrawn else _merge_boxes(boxes, self._moving_shown)
        if changed is not None and self._vao_resting is not None and self._resting_moved:
            for where in (vertices[self._resting_vertices], self._resting_before):
                changed = _merge_boxes(changed, self._bands(where, self._resting_by_corner, pad))
        self._moving_shown, self._redrawn = boxes, False
        return None if changed is None else _coalesce(changed)

    def _bands(self, points: np.ndarray, faces_by_corner: np.ndarray, pad: int,
               size: tuple[int, int] | None = None) -> list[tuple[int, int, int, int]]:
        """:func:`triangle_bands` of the triangles ``faces_by_corner`` over ``points``
        (their vertices), in a frame of ``size`` (default: the scene's); the whole frame
        where one lies behind the camera (no projected box holds it)."""
        width, height = size or self.scene.size
        clip = _clip_xyw(points, self._mvp)
        w = clip[:, 2]
        if not (w > 1e-6).all():
            return [(0, 0, width, height)]
        x = (clip[:, 0] / w + 1.0) * (0.5 * width)
        y = (clip[:, 1] / w + 1.0) * (0.5 * height)
        return triangle_bands(x, y, faces_by_corner, (width, height), pad)

    def _clear(self) -> None:
        """Clear the bound draw framebuffer to the background (a hook for the grid)."""
        self._ctx.clear(*self._bg, 1.0, depth=1.0)

    def _draw_mesh(self) -> None:
        """The draw call(s) of the mesh, into the bound framebuffer (a hook for the grid)."""
        self._vao.render()

    def _read(self) -> np.ndarray:
        """Read the finished frame back: the caller's own (H, W, 3) array, row 0 at the top
        (or its yuv420p form, :meth:`_read_yuv`)."""
        if self._yuv is not None:
            return self._read_yuv()
        # read into the renderer's own buffer (allocated once), then one copy, flipped
        # (GL rows start at the bottom), which is the caller's to keep
        self._read_fbo.read_into(self._readback, components=3, alignment=1)
        return np.ascontiguousarray(self._readback[::-1])

    def _read_yuv(self) -> np.ndarray:
        """Convert the finished frame to yuv420p on the GPU and read it back: the
        caller's own (H * 3 // 2, W) array (:mod:`festvis.render.yuv`)."""
        from .yuv import yuv420p_planes

        ctx = self._ctx
        convert, fbo, rows = self._yuv
        frame = np.empty(self.scene.frame_shape, dtype=np.uint8)
        luma, cb, cr = yuv420p_planes(frame, self.scene.size)  # contiguous views
        self._final_tex.use(2)
        ctx.disable(ctx.DEPTH_TEST)
        fbo.use()
        boxes = self._changed if self._converted else None
        self._changed, self._converted = None, True
        if boxes is None:
            convert.render(vertices=3)
        for box in boxes or ():  # only where the frame may have changed since the last
            ctx.scissor = _yuv_box(box, self.scene.size[1])
            convert.render(vertices=3)
        ctx.scissor = None
        for k in (0, 1):  # the even and the odd rows of Y
            fbo.read_into(rows[k], components=4, attachment=k, alignment=1)
            luma[k::2] = rows[k]
        fbo.read_into(cb, components=2, attachment=2, alignment=1)
        fbo.read_into(cr, components=2, attachment=3, alignment=1)
        return frame

    def _fxaa(self, vertices: np.ndarray) -> None:
        """The two FXAA passes from the drawn frame into the read-back framebuffer.

        Without ``_copy_out`` (see :data:`FXAA_COPY_OUT`) the mark pass writes the
        frame's colour, in the boxes of this frame and of the one before
        (:func:`_merge_boxes`), bands one above the other drawn as one box where that adds
        few pixels (:func:`_coalesce`): outside this frame's boxes the output then shows
        the background, as drawn. It did so after the frame before; of the pixels it shows
        there now, those in the earlier boxes are written again, with the background
        they show now, and the others were background then and are still.
        """
        self._read_fbo.use()
        self._scene_tex.use(1)
        if self._vao_fixed is not None:
            # only around the moving triangles did the drawn frame change, and FXAA's
            # output looks FXAA_REACH px into it; the whole frame after a new picture
            written = self._moving_changed(vertices, FXAA_REACH)
            if written is None:
                written = [(0, 0, *self.scene.size)]
            self._fxaa_passes(written)
            self._changed = written
            return
        boxes = self._fxaa_regions(vertices)
        if self._copy_out:
            self._fxaa_passes(boxes)
            return
        written = _coalesce(_merge_boxes(boxes, self._fxaa_shown))
        self._fxaa_shown = boxes
        self._fxaa_passes(written)
        self._changed = written  # nothing outside them changed (for _read_yuv)

    def _fxaa_passes(self, boxes: list[tuple[int, int, int, int]]) -> None:
        """Mark and smooth the pixels of the scissor ``boxes`` (x, y from the bottom, w, h).

        Each pass goes over all the boxes before the next begins: llvmpipe draws what was
        queued for a framebuffer whenever another is bound, and two binds per box cost more
        than the passes themselves (0.9 ms a frame on 15 bands).
        """
        ctx = self._ctx
        mark_fbo = self._mark_fbo or self._read_fbo
        # pass 1 writes every pixel's edge mark (and its colour, without copy_out)
        mark_fbo.use()
        ctx.depth_func = "1"
        for box in boxes:
            ctx.scissor = box
            self._fxaa_mark[1].render(vertices=3)
        ctx.scissor = None
        # pass 2: at depth 0.5, where the mark is 0 (an edge)
        self._read_fbo.use()
        ctx.depth_func = ">"
        for box in boxes:
            ctx.scissor = box
            self._fxaa_smooth[1].render(vertices=3)
        ctx.scissor = None
        ctx.depth_func = "<"

    def _fxaa_regions(self, vertices: np.ndarray, size: tuple[int, int] | None = None,
                      faces_by_corner: np.ndarray | None = None
                      ) -> list[tuple[int, int, int, int]]:
        """The boxes FXAA smooths (arguments as :meth:`_fxaa_boxes`): the band boxes, or,
        where a triangle crosses more than two bands, the rectangle around the mesh (none
        off screen)."""
        boxes = self._fxaa_boxes(vertices, size, faces_by_corner)
        if boxes is None:
            rect = self._pixel_rect(vertices, size)
            boxes = [] if rect is None else [rect]
        return boxes

    def _fxaa_boxes(self, vertices: np.ndarray, size: tuple[int, int] | None = None,
                    faces_by_corner: np.ndarray | None = None
                    ) -> list[tuple[int, int, int, int]] | None:
        """Scissor boxes, one per band of :data:`FXAA_BAND` rows, holding every pixel
        FXAA can change: those within a pixel of the mesh (all others are flat
        background, which FXAA leaves as it is). In a frame of ``size`` (default: the
        scene's), for the mesh of ``faces_by_corner`` ((3, F) vertex indices; default:
        the scene's).

        Band b reaches from the leftmost to the rightmost projected vertex of bands
        b - 1 .. b + 1, + 2 px: it holds every triangle crossing it whose vertices lie no
        more than two bands apart, which is checked (else None: one box around the
        mesh). A mesh with a head and shoulders fills the frame's width at the bottom,
        but its bands leave out most of the background beside the head (bundled head,
        640x480: 44 % of the frame is smoothed instead of all of it, 2 ms less CPU a
        frame). None also when a vertex lies behind the camera.
        """
        width, height = size or self.scene.size
        faces = self._faces_by_corner if faces_by_corner is None else faces_by_corner
        clip = _clip_xyw(vertices, self._mvp)
        w = clip[:, 2]
        if not (w > 1e-6).all():
            return None
        x = (clip[:, 0] / w + 1.0) * (0.5 * width)
        n_bands = height // FXAA_BAND + 3  # with one below and one above the frame
        band = np.floor((clip[:, 1] / w + 1.0) * (0.5 * height / FXAA_BAND))
        band = (np.clip(band, -1, n_bands - 2) + 1).astype(np.int16)  # 0: below the frame
        b0, b1, b2 = band[faces[0]], band[faces[1]], band[faces[2]]
        span = np.maximum(np.maximum(b0, b1), b2) - np.minimum(np.minimum(b0, b1), b2)
        if span.max() > 2:
            return None
        lo = np.full(n_bands + 2, np.inf, dtype=x.dtype)
        hi = np.full(n_bands + 2, -np.inf, dtype=x.dtype)
        np.minimum.at(lo, band + 1, x)
        np.maximum.at(hi, band + 1, x)
        lo = np.minimum(np.minimum(lo[:-2], lo[1:-1]), lo[2:])[1:n_bands - 1]
        hi = np.maximum(np.maximum(hi[:-2], hi[1:-1]), hi[2:])[1:n_bands - 1]
        seen = hi >= lo  # the bands inside the frame with a vertex in or beside them
        x0 = np.maximum(0, np.floor(lo[seen]) - 2).astype(int).tolist()
        x1 = np.minimum(width, np.ceil(hi[seen]) + 2).astype(int).tolist()
        boxes = []
        for b, a, z in zip(np.flatnonzero(seen).tolist(), x0, x1, strict=True):
            y0, y1 = b * FXAA_BAND, min(height, (b + 1) * FXAA_BAND)
            if z > a and y1 > y0:
                boxes.append((a, y0, z - a, y1 - y0))
        return boxes

    def _pixel_rect(self, vertices: np.ndarray, size: tuple[int, int] | None = None
                    ) -> tuple[int, int, int, int] | None:
        """GL scissor box (x, y from the bottom, w, h) around the projected vertices + 2 px.

        In a frame of ``size`` (default: the scene's).

        The eight corners of the vertices' bounding box are projected, not every vertex
        (a thousandth of the work, which took 1-3 ms a frame): the box of the projected
        corners holds every projected vertex, so it may only be larger than the
        vertices' own, and FXAA leaves the extra pixels (flat background, more than a
        pixel from the mesh) exactly as they are; the frames are the same. A box reaching
        behind the camera falls back to the vertices themselves.
        """
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])], dtype=np.float32)
        rect = self._project_rect(corners, size)
        if rect == "behind":
            rect = self._project_rect(vertices, size)
        return None if rect == "behind" else rect

    def _project_rect(self, points: np.ndarray, size: tuple[int, int] | None = None):
        """Scissor box of ``points`` (N, 3): a box, None (off screen) or "behind" (some w <= 0).

        In a frame of ``size`` = (width, height) px (default: the scene's).
        """
        width, height = size or self.scene.size
        clip = _clip_xyw(points, self._mvp)
        w = clip[:, 2]
        front = w > 1e-6
        if not front.all():
            if len(points) == 8:
                return "behind"
            if not front.any():
                return None
        ndc = clip[front, :2] / w[front, None]
        lo = np.floor((np.clip(ndc.min(axis=0), -1, 1) + 1) * 0.5 * (width, height)) - 2
        hi = np.ceil((np.clip(ndc.max(axis=0), -1, 1) + 1) * 0.5 * (width, height)) + 2
        x0, y0 = max(0, int(lo[0])), max(0, int(lo[1]))
        x1, y1 = min(width, int(hi[0])), min(height, int(hi[1]))
        if x1 <= x0 or y1 <= y0:
            return None
        return (x0, y0, x1 - x0, y1 - y0)

    def _release(self) -> None:
        # the shared context stays (and the texture, in its cache, for the next renderer)
        names = ("_vao", "_vbo_pos", "_vbo_nrm", "_vbo_uv", "_ibo", "_prog",
                 "_read_fbo", "_mark_fbo", "_single_fbo", "_draw_fbo", "_scene_tex")
        ctx = getattr(self, "_ctx", None)
        if ctx is None:
            return
        self._ctx = None
        with GL_LOCK:
            if _SHARED is None or _SHARED[1] is not ctx:  # made before a fork: not ours
                return
            with ctx:
                for name in names:
                    res = getattr(self, name, None)
                    if res is not None:
                        with contextlib.suppress(Exception):
                            res.release()
                passes = (getattr(self, "_fxaa_mark", None), getattr(self, "_fxaa_smooth", None))
                for res in [r for pair in passes if pair for r in pair]:
                    with contextlib.suppress(Exception):
                        res.release()
                for res in getattr(self, "_buffers", ()):
                    with contextlib.suppress(Exception):
                        res.release()
                if self._texture_key is not None:
                    self._textures.release(self._texture_key)
                    self._texture_key = None
            self._texture = None


class GridRenderer(ModernGLRenderer):
    """Several meshes of one scene side by side, drawn into one frame in one pass.

    For ``festvis compare``'s video: one framebuffer holds ``n_cells`` cells of
    ``scene.size`` each, ``cols`` to a row and ``gutter`` px apart. Each frame uploads
    every cell's vertices at once, draws each cell's mesh in its own viewport (the
    scene's camera, lights and texture: one shader program, one vertex array), smooths
    each drawn cell's edges with FXAA in the cell's own band boxes (:meth:`_fxaa`) and
    reads the grid back once, where a renderer per cell would do all of that once per
    cell, and the cells would then be copied into the grid.

    Every cell's fixed triangles (:attr:`Scene.fixed_faces` of ``scene``) are drawn
    once, into one picture of the whole grid that each frame starts from
    (:meth:`_start_grid_from_fixed`); FXAA and the yuv420p pass then run around the drawn
    cells' moving triangles only.

    A cell whose vertices and normals are those it was last drawn with is not drawn
    again (its picture is still in the framebuffer), and one with the very vertices and
    normals of another cell of the same frame is that cell's picture: in a comparison
    the models often rest in the same pose in pauses, and hold their last pose to the
    end of a longer recording.

    A cell shows what a :class:`ModernGLRenderer` of ``scene`` shows for the same
    vertices (``tests/test_compare_video.py`` states how closely): the viewport moves
    the picture by whole pixels, and the gutter of background between the cells keeps
    FXAA, which looks up to 5 px around a pixel, inside its cell. Only where a cell's
    mesh reaches its border (the mouth close-up) does FXAA there see the gutter where a
    single renderer sees its frame's edge pixels repeated.
    """

    name = "moderngl-grid"
    #: the cells not drawn keep their pictures, so the boxes of a cell's frame before
    #: are those of the frame it was last drawn in; the second target keeps it simple
    #: (with a picture of the fixed triangles the mark pass writes the colour instead)
    FXAA_COPY_OUT = True

    def can_go_on(self) -> bool:
        """No: its frames are views into its own buffer, which the next frame overwrites
        (its caller, compare, copies them); it is made for one comparison."""
        return False

    def __init__(self, scene: Scene, n_cells: int, cols: int, gutter: int = 8) -> None:
        import dataclasses

        if n_cells < 1 or cols < 1 or gutter < 0:
            raise ValueError("a grid needs at least one cell and one column, gutter >= 0")
        if scene.pixel_format == "yuv420p" and \
                "yuv420p" not in self.grid_formats(scene.size, n_cells, cols, gutter):
            raise ValueError(f"no yuv420p grid of {scene.size[0]}x{scene.size[1]} cells "
                             f"(see GridRenderer.grid_formats)")
        cols = min(cols, n_cells)
        rows = -(-n_cells // cols)
        cw, ch = scene.size
        width, height = cols * cw + (cols - 1) * gutter, rows * ch + (rows - 1) * gutter
        self.cell_scene = scene
        self.n_cells = n_cells
        #: GL viewports (x, y from the bottom, w, h) of the cells, cell 0 at the top left
        self.viewports = [((j % cols) * (cw + gutter), height - ch - (j // cols) * (ch + gutter),
                           cw, ch) for j in range(n_cells)]
        n = scene.n_vertices
        #: what each cell's region of the framebuffer shows: (vertices, normals) or None
        self._shown: list[tuple[np.ndarray, np.ndarray] | None] = [None] * n_cells
        self._to_draw: list[int] = list(range(n_cells))
        self._selected: list[int] | None = None  # set while render_cells draws
        self._cleared = False
        #: the fixed triangles of each cell (Scene.fixed_faces) come first, all cells'
        #: before any cell's others: drawn once into a picture of the whole grid (with
        #: gutters at least FXAA's reach wide: FXAA in a drawn cell must not see the cell
        #: beside it, which shows only its fixed triangles in the drawn frame)
        nf = scene.fixed_faces if (self.FIXED_LAYER and scene.samples == 1 and scene.fxaa
                                   and gutter >= FXAA_REACH
                                   and scene.fixed_faces < len(scene.faces)) else 0
        self._nf = nf
        if nf:
            self.FXAA_COPY_OUT = False  # the grid's own: the mark pass writes the colour
        parts = [scene.faces[:nf] + j * n for j in range(n_cells)] + \
            [scene.faces[nf:] + j * n for j in range(n_cells)]
        grid = dataclasses.replace(
            scene, size=(width, height), n_vertices=n * n_cells, faces=np.concatenate(parts),
            uv=None if scene.uv is None else np.tile(scene.uv, (n_cells, 1)),
            fixed_faces=0, resting_faces=0)
        super().__init__(grid)
        self._cell_faces_by_corner = np.ascontiguousarray(
            np.asarray(scene.faces, dtype=np.intp).T)
        if nf:
            with GL_LOCK, self._ctx:
                self._setup_grid_fixed(scene)

    def _setup_grid_fixed(self, scene: Scene) -> None:
        """The picture of every cell's fixed triangles (:meth:`_start_grid_from_fixed`)."""
        self._grid_fixed_fbo = self._picture_framebuffer(self.scene.size)
        faces = np.asarray(scene.faces)
        self._cell_fixed_vertices = np.unique(faces[:self._nf])
        self._cell_moving_vertices, self._cell_moving_by_corner = _local_corners(
            faces[self._nf:])
        #: each cell's fixed vertex data the picture shows; each cell's moving boxes (in
        #: its own frame) when it was last drawn
        self._grid_held: list[tuple[np.ndarray, np.ndarray]] | None = None
        self._cell_moving_shown: list[list[tuple[int, int, int, int]]] = \
            [[] for _ in range(self.n_cells)]
        self._frame: tuple[np.ndarray, np.ndarray] | None = None
        self._redrawn = False

    def _setup_program(self, scene: Scene) -> None:
        super()._setup_program(scene)
        cam = self.cell_scene.camera  # each cell's projection has the cell's aspect
        mvp = cam.projection_matrix(self.cell_scene.aspect) @ cam.view_matrix()
        self._mvp = mvp.astype(np.float32)
        self._prog["mvp"].write(mvp.T.astype("f4").tobytes())

    def _clear(self) -> None:
        if self._nf:
            self._start_grid_from_fixed()
            return
        if not self._cleared or len(self._to_draw) == self.n_cells:
            super()._clear()  # the gutters and empty cells too, once at least
            self._cleared = True
            return
        for j in self._to_draw:  # the other cells keep their pictures
            self._ctx.clear(*self._bg, 1.0, depth=1.0, viewport=self.viewports[j])

    def _start_grid_from_fixed(self) -> None:
        """Begin the frame with the picture of every cell's fixed triangles (and the
        background): drawn at the first frame, and again, with every cell then drawn,
        in a frame where a cell's fixed vertices are not those it shows (as
        :meth:`ModernGLRenderer._start_from_fixed` for one head). Every cell's region of
        the drawn frame then shows the fixed triangles only; FXAA reads the drawn cells'
        regions only, where their other triangles are drawn next."""
        ctx = self._ctx
        vertices, normals = self._frame
        n, idx = self.cell_scene.n_vertices, self._cell_fixed_vertices
        cells = [(vertices[j * n + idx], normals[j * n + idx]) for j in range(self.n_cells)]
        held = self._grid_held
        if held is None or not all(_same(h, c) for h, c in zip(held, cells, strict=True)):
            self._grid_fixed_fbo.use()
            ctx.clear(*self._bg, 1.0, depth=1.0)
            count = 3 * self._nf
            for j in range(self.n_cells):
                ctx.viewport = ctx.scissor = self.viewports[j]
                self._vao.render(vertices=count, first=j * count)
            ctx.scissor = None
            ctx.viewport = (0, 0, *self.scene.size)
            self._grid_held = cells
            self._redrawn = True
            self._to_draw = list(range(self.n_cells))  # every cell's region anew
        ctx.copy_framebuffer(self._draw_fbo, self._grid_fixed_fbo)
        self._draw_fbo.use()

    def _draw_mesh(self) -> None:
        ctx = self._ctx
        start = 3 * self._nf * self.n_cells  # after every cell's fixed triangles
        count = 3 * (len(self.cell_scene.faces) - self._nf)
        for j in self._to_draw:
            ctx.viewport = self.viewports[j]
            ctx.scissor = self.viewports[j]  # nothing of a cell's mesh outside its cell
            self._vao.render(vertices=count, first=start + j * count)
        ctx.scissor = None
        ctx.viewport = (0, 0, *self.scene.size)

    def _fxaa(self, vertices: np.ndarray) -> None:
        """FXAA for the cells drawn this frame, in each cell's band boxes.

        Each drawn cell's :meth:`_fxaa_regions` (in the cell's own frame, moved by its
        viewport) hold every pixel FXAA can change; every other pixel of the cell is
        background as drawn. The draw wrote the cells into FXAA's output as well (the
        renderer's ``_copy_out``; the cells' clear cleared it there too); without that
        second target, the mark pass writes the colour in the boxes only, so a drawn
        cell's region of the output is cleared to the background first. The other cells
        keep their smoothed pictures of the frame they were drawn in. One box around the
        whole grid (the meshes' rectangle) smoothed, for four heads at 640x480, 1288x968 px
        a frame, the bands about half of that (issue 16).
        """
        ctx = self._ctx
        self._read_fbo.use()
        self._scene_tex.use(1)
        if self._nf:
            self._fxaa_moving(vertices)
            return
        n = self.cell_scene.n_vertices
        size = self.cell_scene.size
        boxes: list[tuple[int, int, int, int]] = []
        for j in self._to_draw:
            x, y, _, _ = self.viewports[j]
            cell = vertices[j * n:(j + 1) * n]
            cell_boxes = self._fxaa_regions(cell, size, self._cell_faces_by_corner)
            if not self._copy_out:
                ctx.clear(*self._bg, 1.0, depth=1.0, viewport=self.viewports[j])
            boxes += [(bx + x, by + y, bw, bh) for bx, by, bw, bh in _coalesce(cell_boxes)]
        if boxes:
            self._fxaa_passes(boxes)

    def _fxaa_moving(self, vertices: np.ndarray) -> None:
        """FXAA with the fixed triangles' picture: for each drawn cell, around its moving
        triangles now and when it was last drawn (elsewhere its region of the output
        still shows what it did then); every cell whole after the picture was drawn."""
        n = self.cell_scene.n_vertices
        size = self.cell_scene.size
        boxes: list[tuple[int, int, int, int]] = []
        for j in self._to_draw:
            x, y, _, _ = self.viewports[j]
            points = vertices[j * n + self._cell_moving_vertices]
            now = self._bands(points, self._cell_moving_by_corner, FXAA_REACH, size)
            written = _coalesce(_merge_boxes(now, self._cell_moving_shown[j]))
            self._cell_moving_shown[j] = now
            boxes += [(bx + x, by + y, bw, bh) for bx, by, bw, bh in written]
        if self._redrawn:  # every cell in full (FXAA smooths within the cells only)
            boxes = list(self.viewports)
            self._redrawn = False
        if boxes:
            self._fxaa_passes(boxes)
        self._changed = boxes  # for _read_yuv: nothing else changed

    @classmethod
    def grid_formats(cls, cell: tuple[int, int], n_cells: int, cols: int,
                     gutter: int = 8) -> tuple[str, ...]:
        """The pixel formats a grid of ``n_cells`` cells of ``cell`` draws itself: yuv420p
        where the whole frame can be converted on the GPU and every cell's planes are
        whole 2x2 blocks of it (even cell sizes and gutter)."""
        cols = min(cols, n_cells)
        rows = -(-n_cells // cols)
        size = (cols * cell[0] + (cols - 1) * gutter, rows * cell[1] + (rows - 1) * gutter)
        even = cell[0] % 2 == 0 and cell[1] % 2 == 0 and gutter % 2 == 0
        return cls.native_formats(size) if even else ("rgb24",)

    def _read(self) -> np.ndarray:
        if self._yuv is not None:
            return self._read_yuv()  # the whole grid in yuv420p, the caller's own
        # no copy: the cells are copied out of this buffer by the caller
        self._read_fbo.read_into(self._readback, components=3, alignment=1)
        return self._readback[::-1]

    def _render(self, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
        if self._selected is None:  # render() itself, not render_cells: every cell
            self._to_draw = list(range(self.n_cells))
            self._shown = [None] * self.n_cells
        self._frame = (vertices, normals)
        return super()._render(vertices, normals)

    def render_cells(self, vertices, normals) -> list[np.ndarray]:
        """Render one mesh per cell; return one (H, W, 3) uint8 view per cell, row 0 at top.

        ``vertices`` and ``normals``: one (V, 3) array per cell, in cm. The views look
        into the renderer's read-back buffer, which the next call overwrites: copy
        what is to be kept. (:meth:`render` of all cells' vertices concatenated gives
        the whole grid, also as such a view, every cell drawn.) With a scene whose
        ``pixel_format`` is yuv420p (sizes of :meth:`grid_formats`), each cell is its
        (Y, Cb, Cr) planes instead: views of (H, W), (H/2, W/2) and (H/2, W/2) uint8.
        """
        if len(vertices) != self.n_cells or len(normals) != self.n_cells:
            raise ValueError(f"expected {self.n_cells} vertex and normal arrays, got "
                             f"{len(vertices)} and {len(normals)}")
        check = self.cell_scene.check_vertices
        cells = [(check(v), check(nr)) for v, nr in zip(vertices, normals, strict=True)]
        source = list(range(self.n_cells))  # the cell whose picture each cell shows
        self._to_draw = []
        for j, cell in enumerate(cells):
            twin = next((i for i in range(j) if source[i] == i and _same(cells[i], cell)), None)
            if twin is not None:
                source[j] = twin
                self._shown[j] = None  # not drawn: its region does not show this frame
            elif not _same(self._shown[j], cell):
                self._to_draw.append(j)
                self._shown[j] = (cell[0].copy(), cell[1].copy())
        self._selected = self._to_draw
        try:
            frame = self.render(np.concatenate([v for v, _ in cells]),
                                np.concatenate([nr for _, nr in cells]))
        finally:
            self._selected = None
        width, height = self.scene.size
        if frame.ndim == 2:  # yuv420p: every cell's planes (even offsets and sizes)
            from .yuv import yuv420p_planes

            luma, cb, cr = yuv420p_planes(frame, (width, height))
            views = [(luma[height - y - h:height - y, x:x + w],
                      cb[(height - y - h) // 2:(height - y) // 2, x // 2:(x + w) // 2],
                      cr[(height - y - h) // 2:(height - y) // 2, x // 2:(x + w) // 2])
                     for x, y, w, h in self.viewports]
        else:
            views = [frame[height - y - h:height - y, x:x + w]
                     for x, y, w, h in self.viewports]
        return [views[i] for i in source]


def _same(a: tuple[np.ndarray, np.ndarray] | None, b: tuple[np.ndarray, np.ndarray]) -> bool:
    """Whether two (vertices, normals) pairs (of cells, of a picture's triangles) are the
    same, value for value."""
    return a is not None and np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
