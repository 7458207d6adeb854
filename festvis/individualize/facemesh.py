"""Face landmarks found automatically in a photo: MediaPipe's face models run by LiteRT.

Two small TensorFlow Lite models from Google's MediaPipe 0.10.21 (Apache-2.0; the files
and their licence are in ``models/`` beside this module, see ``models/SOURCE.md``):

``face_detection_short_range.tflite``
    BlazeFace: the photo letterboxed to 128x128 gives 896 anchor boxes, each with a
    score, a box and six key points (eyes, nose tip, mouth, ears).
``face_landmark.tflite``
    The face mesh: a 192x192 crop, rotated so that the eyes are level, gives 468 points
    (x, y in crop pixels, z a relative depth) and a face score.

They run on Google's LiteRT runtime (``ai-edge-litert``, the ``festvis[auto]`` extra),
which works with NumPy 2; the pre- and post-processing (letterbox, anchors, weighted
non-maximum suppression, the rotated crop, re-cropping on the found mesh) is done here
with NumPy and Pillow, as MediaPipe's own graphs do it. Everything runs offline.

Pixel coordinates as everywhere in festvis: origin at the top-left corner, x right,
y down, pixel centres at half-integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import FestvisError, InputError

MODEL_DIR = Path(__file__).with_name("models")
DETECTOR = MODEL_DIR / "face_detection_short_range.tflite"
LANDMARKER = MODEL_DIR / "face_landmark.tflite"
#: The extra that installs the runtime.
EXTRA = "festvis[auto]"
DETECT_SIZE = 128
MESH_SIZE = 192
#: Below this detector score a box is not a face (MediaPipe's threshold).
MIN_DETECTION = 0.5
#: Below this the mesh model says the crop holds no face.
MIN_PRESENCE = 0.5
#: How much larger than the face the landmark crop is (MediaPipe's 1.5).
CROP_SCALE = 1.5
#: Mesh points whose line sets the crop's rotation: the outer eye corners.
EYE_RIGHT_OUTER, EYE_LEFT_OUTER = 33, 263


class MissingExtraError(FestvisError):
    """The automatic landmarks need the ``festvis[auto]`` extra, which is not installed."""


class NoFaceError(InputError):
    """No face was found in the photo."""


@dataclass(frozen=True)
class FaceMesh:
    """The 468 face-mesh points found in one photo.

    Attributes
    ----------
    points
        (468, 3): x, y in photo pixels; z relative depth in the same pixel units
        (negative towards the camera), as the model gives it.
    score
        The mesh model's face score, 0..1.
    detection
        The detector's score of the face box that seeded the crop, 0..1.
    size
        (width, height) of the photo.
    """

    points: np.ndarray
    score: float
    detection: float
    size: tuple[int, int]


@cache
def _interpreter(path: Path):
    try:
        from ai_edge_litert.interpreter import Interpreter, OpResolverType
    except ImportError:
        raise MissingExtraError(f"automatic landmarks (--auto) need the optional runtime: "
                                f"pip install \"{EXTRA}\"") from None
    # the reference kernels, without the XNNPACK delegate: the same figures on every
    # machine (and no delegate banner on stderr); the two models take ~20 ms a photo
    it = Interpreter(model_path=str(path), num_threads=1,
                     experimental_op_resolver_type=OpResolverType.BUILTIN_WITHOUT_DEFAULT_DELEGATES)
    it.allocate_tensors()
    return it


def runtime_available(raise_missing: bool = False) -> bool:
    """Whether the LiteRT runtime of the ``festvis[auto]`` extra can be imported.

    With ``raise_missing``, raise :class:`MissingExtraError` (one line naming the
    extra) instead of returning False.
    """
    try:
        _interpreter(DETECTOR)
    except MissingExtraError:
        if raise_missing:
            raise
        return False
    return True


def _run(path: Path, tensor: np.ndarray) -> list[np.ndarray]:
    it = _interpreter(path)
    it.set_tensor(it.get_input_details()[0]["index"], tensor[None].astype(np.float32))
    it.invoke()
    outs = sorted(it.get_output_details(), key=lambda d: int(np.prod(d["shape"])), reverse=True)
    return [np.array(it.get_tensor(d["index"])) for d in outs]


# ------------------------------------------------------------------ detection
@cache
def anchors() -> np.ndarray:
    """(896, 2) BlazeFace anchor centres, 0..1 (strides 8, 16, 16, 16; fixed size)."""
    out = []
    for stride, per_cell in ((8, 2), (16, 6)):
        n = DETECT_SIZE // stride
        gy, gx = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n, indexing="ij")
        centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
        out.append(np.repeat(centres, per_cell, axis=0))
    return np.concatenate(out)


def _affine_crop(image: np.ndarray, centre: tuple[float, float], size: float, angle: float,
                 out: int) -> np.ndarray:
    """An ``out`` x ``out`` crop of a square of side ``size`` px around ``centre``,
    rotated by ``angle`` radians (counter-clockwise in the image), as float 0..255."""
    from PIL import Image

    c, s = math.cos(angle), math.sin(angle)
    k = size / out
    # crop pixel (u, v) -> image: centre + R (k (u, v) - size/2)
    a, b = k * c, -k * s
    d, e = k * s, k * c
    cx, cy = centre
    off_x = cx - (a + b) * out / 2
    off_y = cy - (d + e) * out / 2
    im = Image.fromarray(np.ascontiguousarray(image[:, :, :3]))
    crop = im.transform((out, out), Image.Transform.AFFINE, (a, b, off_x, d, e, off_y),
                        resample=Image.Resampling.BILINEAR, fillcolor=(0, 0, 0))
    return np.asarray(crop, dtype=np.float32)


def _crop_to_image(pts: np.ndarray, centre: tuple[float, float], size: float, angle: float,
                   out: int) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    k = size / out
    u = pts[:, 0] * k - size / 2
    v = pts[:, 1] * k - size / 2
    res = pts.astype(float).copy()
    res[:, 0] = centre[0] + c * u - s * v
    res[:, 1] = centre[1] + s * u + c * v
    if res.shape[1] > 2:
        res[:, 2] = pts[:, 2] * k
    return res


@dataclass(frozen=True)
class Detection:
    """A face box: centre and size in photo pixels, the six key points, the score."""

    centre: tuple[float, float]
    width: float
    height: float
    keypoints: np.ndarray  # (6, 2) px
    score: float


def detect_faces(image: np.ndarray) -> list[Detection]:
    """Faces found by BlazeFace (short range) in an (H, W, 3) uint8 photo, best first."""
    img = np.asarray(image)
    h, w = img.shape[:2]
    side = float(max(w, h))  # letterbox: the photo centred in a square
    crop = _affine_crop(img, (w / 2, h / 2), side, 0.0, DETECT_SIZE)
    reg, cls = _run(DETECTOR, crop / 127.5 - 1.0)
    reg = reg.reshape(-1, 16)
    score = 1.0 / (1.0 + np.exp(-np.clip(cls.reshape(-1).astype(float), -80, 80)))
    keep = np.flatnonzero(score >= MIN_DETECTION)
    if len(keep) == 0:
        return []
    anc = anchors()
    r = reg[keep] / DETECT_SIZE
    a = anc[keep]
    cx, cy = r[:, 0] + a[:, 0], r[:, 1] + a[:, 1]
    bw, bh = r[:, 2], r[:, 3]
    kp = r[:, 4:16].reshape(-1, 6, 2) + a[:, None, :]
    boxes = np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], axis=1)
    sc = score[keep]
    order = list(np.argsort(-sc, kind="stable"))
    out: list[Detection] = []
    ox, oy = w / 2 - side / 2, h / 2 - side / 2
    while order:  # weighted non-maximum suppression (MediaPipe's, IoU 0.3)
        i = order[0]
        rest = np.array(order)
        x0 = np.maximum(boxes[i, 0], boxes[rest, 0])
        y0 = np.maximum(boxes[i, 1], boxes[rest, 1])
        x1 = np.minimum(boxes[i, 2], boxes[rest, 2])
        y1 = np.minimum(boxes[i, 3], boxes[rest, 3])
        inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
        area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
        iou = inter / np.maximum(area[i] + area[rest] - inter, 1e-12)
        group = rest[iou > 0.3]
        wts = sc[group][:, None]
        box = (boxes[group] * wts).sum(0) / wts.sum()
        kps = (kp[group] * wts[:, :, None]).sum(0) / wts.sum()
        out.append(Detection(
            centre=(float(ox + side * (box[0] + box[2]) / 2),
                    float(oy + side * (box[1] + box[3]) / 2)),
            width=float(side * (box[2] - box[0])), height=float(side * (box[3] - box[1])),
            keypoints=np.stack([ox + side * kps[:, 0], oy + side * kps[:, 1]], axis=1),
            score=float(sc[i])))
        order = [j for j in order if j not in set(group.tolist())]
    return out


# ------------------------------------------------------------------ the mesh
def _mesh_in_roi(image: np.ndarray, centre: tuple[float, float], size: float, angle: float
                 ) -> tuple[np.ndarray, float]:
    crop = _affine_crop(image, centre, size, angle, MESH_SIZE)
    mesh, flag = _run(LANDMARKER, crop / 255.0)
    pts = mesh.reshape(-1, 3)
    presence = float(1.0 / (1.0 + math.exp(-float(np.clip(flag.reshape(-1)[0], -100, 100)))))
    return _crop_to_image(pts, centre, size, angle, MESH_SIZE), presence


def _roi_from_points(pts: np.ndarray) -> tuple[tuple[float, float], float, float]:
    """MediaPipe's face_landmarks_to_roi: eyes level, the points' box, 1.5 times, square."""
    er, el = pts[EYE_RIGHT_OUTER, :2], pts[EYE_LEFT_OUTER, :2]
    angle = math.atan2(el[1] - er[1], el[0] - er[0])
    c, s = math.cos(angle), math.sin(angle)
    # box in the rotated frame
    rot = pts[:, :2] @ np.array([[c, -s], [s, c]])
    lo, hi = rot.min(0), rot.max(0)
    mid = (lo + hi) / 2
    centre = (c * mid[0] - s * mid[1], s * mid[0] + c * mid[1])
    return (float(centre[0]), float(centre[1])), float(max(hi - lo) * CROP_SCALE), angle


def find_face_mesh(image: np.ndarray, refine: int = 2, source: str | None = None) -> FaceMesh:
    """The face mesh of the largest-scoring face in ``image`` (H, W, 3) uint8.

    The detector's box seeds a crop rotated to level the eyes (its key points); the
    mesh found there sets the next crop (``refine`` times), as MediaPipe tracks a face
    from one video frame to the next.

    Raises
    ------
    MissingExtraError
        Without the ``festvis[auto]`` extra.
    NoFaceError
        If no face is found.
    """
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] < 3:
        raise InputError("expected an RGB photo", file=source)
    dets = detect_faces(img)
    if not dets:
        raise NoFaceError("no face found in the photo (the face detector needs a frontal face "
                          "that fills at least a tenth of the picture)", file=source)
    det = dets[0]
    re, le = det.keypoints[0], det.keypoints[1]  # the person's right eye, left eye
    angle = math.atan2(le[1] - re[1], le[0] - re[0])
    size = max(det.width, det.height) * CROP_SCALE
    pts, presence = _mesh_in_roi(img, det.centre, size, angle)
    for _ in range(refine):
        centre, size, angle = _roi_from_points(pts)
        pts, presence = _mesh_in_roi(img, centre, size, angle)
    if presence < MIN_PRESENCE:
        raise NoFaceError(f"the face landmark model found no face in the detected box "
                          f"(score {presence:.2f})", file=source)
    h, w = img.shape[:2]
    return FaceMesh(points=pts, score=presence, detection=det.score, size=(int(w), int(h)))
