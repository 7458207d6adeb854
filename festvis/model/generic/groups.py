"""Point groups and landmarks of the generic head."""

from __future__ import annotations

import numpy as np

from .articulation import Fields
from .points import PointSet


def make_groups(points: PointSet, pf: Fields) -> dict[str, np.ndarray]:
    """Point groups: the guide groups of guided PCA and descriptive ones.

    ``pf`` are the gesture fields of the points (``fields.rows(points.vertex)``).
    ``jaw``: points carried by the mandible and not by the lips (chin, jaw line, the lower
    incisor) — the jaw1/jaw2 guide points (the paper's Fig. 2). ``lips``: the 30 lip contour
    points (lips1-3). ``larynx``: the neck points (lar1).
    """
    names = points.names
    jaw, lip, lar = pf.jaw, pf.lip, pf.larynx_weight

    def pick(pred) -> np.ndarray:
        return np.array([i for i, n in enumerate(names) if pred(i, n)], dtype=np.int64)

    kind = points.kind
    groups = {
        "lips": pick(lambda i, n: kind[i] == "lip"),
        "lip_outer": pick(lambda i, n: "outer" in n or n.startswith("lip_corner")),
        "lip_inner": pick(lambda i, n: "inner" in n or n.startswith("lip_corner")),
        "lip_upper_inner": pick(lambda i, n: n.startswith("lip_upper_inner")),
        "lip_lower_inner": pick(lambda i, n: n.startswith("lip_lower_inner")),
        "upper_lip": pick(lambda i, n: n.startswith("lip_upper")),
        "lower_lip": pick(lambda i, n: n.startswith("lip_lower")),
        "eyes": pick(lambda i, n: kind[i] == "eye"),
        "teeth": pick(lambda i, n: kind[i] == "tooth"),
        "larynx": pick(lambda i, n: kind[i] == "neck"),
        "jaw": pick(lambda i, n: n == "lower_incisor" or (
            kind[i] == "bead" and jaw[i] >= 0.9 and lip[i] <= 0.25)),
        "perioral": pick(lambda i, n: n.startswith("perioral")),
        "nose": pick(lambda i, n: n.startswith(("nose", "subnasale"))),
        "skull": pick(lambda i, n: kind[i] in ("bead", "eye") and jaw[i] < 0.01
                      and lip[i] < 0.01 and lar[i] < 0.01),
    }
    groups["flesh"] = pick(lambda i, n: kind[i] in ("bead", "neck"))
    return groups


def make_landmarks(points: PointSet) -> dict[str, int]:
    """Named points the measures and the individualization use."""
    ix = points.index
    lm = {
        "nose_root": ix("nose_root"),
        "nose_tip": ix("nose_tip"),
        "subnasale": ix("subnasale"),
        "pogonion": ix("pogonion"),
        "menton": ix("menton"),
        "upper_incisor": ix("upper_incisor"),
        "lower_incisor": ix("lower_incisor"),
        "lip_upper_inner_mid": ix("lip_upper_inner_3"),
        "lip_lower_inner_mid": ix("lip_lower_inner_3"),
        "lip_upper_outer_mid": ix("lip_upper_outer_3"),
        "lip_lower_outer_mid": ix("lip_lower_outer_3"),
        "lip_corner_left": ix("lip_corner_left"),
        "lip_corner_right": ix("lip_corner_right"),
    }
    for side in ("left", "right"):
        for part in ("inner", "outer", "upper", "lower"):
            lm[f"eye_{side}_{part}"] = ix(f"eye_{side}_{part}")
    lm["chin"] = ix("pogonion")
    lm["larynx_front"] = ix("neck_0_1")  # MakeHuman's neck is most forward under the chin
    lm["neck_left"] = ix("neck_1_2")
    lm["neck_right"] = ix("neck_1_0")
    for side, s in (("left", 1.0), ("right", -1.0)):  # the bead nearest the cheek centre
        target = np.array([s * 4.6, -4.2])
        beads = [i for i, n in enumerate(points.names) if n.startswith("bead_")]
        d = np.linalg.norm(points.rest[beads, :2] - target, axis=1)
        lm[f"cheek_{side}"] = beads[int(np.argmin(d))]
    lm["gonion_left"] = ix("jawline_left_9")
    lm["gonion_right"] = ix("jawline_right_9")
    return lm
