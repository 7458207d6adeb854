"""Viseme selection and key frames: from phones in context to timed targets.

The package has three parts, each one concept:

:mod:`festvis.visemes.map`
    viseme maps (TOML in ``viseme_maps/``): which corpus viseme each canonical phone
    calls for in its context, and where in the segment its key frame lies;
:mod:`festvis.visemes.targets`
    :class:`Target` (a key frame or held span: which viseme, when) and its parameters;
:mod:`festvis.visemes.placement`
    :func:`place_targets` (pure: segments in, targets out, one function per phone
    class over a :class:`~festvis.visemes.placement.FrameGrid`) and
    :func:`select_targets` (also attaches each target's ``alpha`` from a model).

Frame rules (``n_frames``, the valid frame rates) are :mod:`festvis.frames`; they are
importable from here too. Times are in seconds; frame ``k`` shows time ``k / fps``.
"""

from ..frames import FPS_NAMES, MAX_FPS, check_fps, fps_fraction, fps_text, n_frames, parse_fps
from .map import (
    ALIGNS,
    CONTEXT_CLASSES,
    CORPUS_CONSONANTS,
    CORPUS_VOWELS,
    FALLBACKS,
    POLICIES,
    REST,
    SNAP_MODES,
    ConsonantRule,
    ContextPolicy,
    Placement,
    VisemeMap,
    VowelRule,
    load_viseme_map,
    parse_viseme_map,
)
from .placement import FrameGrid, place_targets, select_targets
from .targets import Target, attach_alpha, target_matrix

__all__ = [
    "ALIGNS",
    "CONTEXT_CLASSES",
    "CORPUS_CONSONANTS",
    "CORPUS_VOWELS",
    "FALLBACKS",
    "FPS_NAMES",
    "MAX_FPS",
    "POLICIES",
    "REST",
    "SNAP_MODES",
    "ConsonantRule",
    "ContextPolicy",
    "FrameGrid",
    "Placement",
    "Target",
    "VisemeMap",
    "VowelRule",
    "attach_alpha",
    "check_fps",
    "fps_fraction",
    "fps_text",
    "load_viseme_map",
    "n_frames",
    "parse_fps",
    "parse_viseme_map",
    "place_targets",
    "select_targets",
    "target_matrix",
]
