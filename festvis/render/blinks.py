"""Eye blinks: a seeded schedule at a natural rate, drawn as one more render channel.

Blinks are a rendering matter only: they do not touch the articulatory curves (``festvis
curves`` writes the same numbers with or without them). Each blink closes the lids with the
MakeHuman face units ``eyeBlinkLeft`` + ``eyeBlinkRight`` (CC0, in the bundled head's
extract), added to the render mesh with a weight that rises from 0 to 1 and falls back; the
weight is one more column of the frame parameters, its displacement one more row of the
basis, so the normals stay a quadratic form in the parameters
(:class:`~festvis.render.scene.LinearMeshNormals`).

The schedule: a renewal process seeded by ``seed`` (default 0), so a video is the same from
run to run. Blink rate :data:`RATE_PER_MIN` = 17 per minute, the mean spontaneous rate of
healthy adults at rest (Bentivoglio et al. 1997, "Analysis of blink rate patterns in normal
subjects", Movement Disorders 12:1028-1034: 17/min at rest, 26/min in conversation, 4.5/min
reading); intervals gamma-distributed (shape 2, so neither clockwork nor bunched) with at
least :data:`MIN_GAP_S` between blinks; each blink lasts 150-300 ms (uniform; the commonly
given range of a spontaneous blink is 100-400 ms), closing in the first third and opening
more slowly in the rest, as lids do. No blink starts in the first 0.5 s.

A model whose render mesh is not the MakeHuman head's (the old procedural head, a model
built from another mesh) has no lids to close: it renders without blinks.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..model.generic.ramps import smoothstep

RATE_PER_MIN = 17.0
MIN_GAP_S = 1.0
DURATION_S = (0.15, 0.30)
#: The share of a blink spent closing.
CLOSING = 1.0 / 3.0
FIRST_S = 0.5


def blink_schedule(duration_s: float, seed: int = 0, rate_per_min: float = RATE_PER_MIN
                   ) -> list[tuple[float, float]]:
    """(start, length) in seconds of every blink in ``duration_s`` seconds."""
    rng = np.random.default_rng(seed)
    mean_gap = 60.0 / rate_per_min
    out = []
    t = FIRST_S + rng.uniform(0.0, mean_gap)
    while t < duration_s:
        length = float(rng.uniform(*DURATION_S))
        out.append((float(t), length))
        t += length + max(MIN_GAP_S, float(rng.gamma(2.0, mean_gap / 2.0)))
    return out


def lid_closure(t: np.ndarray, schedule: list[tuple[float, float]]) -> np.ndarray:
    """Blink weight 0 (open) .. 1 (closed) at times ``t`` (s)."""
    t = np.asarray(t, dtype=float)
    w = np.zeros_like(t)
    for start, length in schedule:
        x = (t - start) / length
        closing = np.clip(x / CLOSING, 0.0, 1.0)
        opening = np.clip((1.0 - x) / (1.0 - CLOSING), 0.0, 1.0)
        phase = np.where(x < CLOSING, closing, opening)
        inside = (x >= 0.0) & (x <= 1.0)
        w = np.maximum(w, np.where(inside, smoothstep(phase), 0.0))
    return w


def frame_weights(n_frames: int, fps: float, seed: int = 0) -> np.ndarray:
    """(n_frames,) blink weight of frame k, at time k / fps."""
    schedule = blink_schedule(n_frames / fps, seed)
    return lid_closure(np.arange(n_frames) / fps, schedule)


#: The face units also pull the skin up to the brows down (by up to 1 cm), which drags the
#: painted brows with them: their displacement fades out between these heights (cm, y),
#: the top of the upper lid's fold and the brows.
LID_TOP_CM = (0.3, 0.9)


@cache
def _makehuman_blink() -> np.ndarray:
    from ..model.generic.makehuman import load_source

    src = load_source()
    d = src.units["eyeBlinkLeft"] + src.units["eyeBlinkRight"]
    lo, hi = LID_TOP_CM
    return d * smoothstep((hi - src.vertices[:, 1]) / (hi - lo))[:, None]


def blink_basis(model) -> np.ndarray | None:
    """(V, 3) cm: the lids closed at weight 1 on ``model``'s render mesh, or None.

    The bundled head's render vertices are MakeHuman's head region in the extract's order, so
    the face units apply as they are; an individualized head keeps that mesh and order. Any
    other mesh has no lids: None.
    """
    try:
        d = _makehuman_blink()
    except (OSError, KeyError):  # pragma: no cover - the extract ships with festvis
        return None
    n = int(np.asarray(model.render_mean).shape[0])
    return d if len(d) == n else None
