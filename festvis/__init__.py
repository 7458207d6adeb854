"""festvis: a visual speech synthesizer driven by phone segmentations.

The pipeline (see ``DESIGN.md`` in the project's shared notes)::

    readers -> phonesets -> visemes -> model -> coarticulation -> render -> video

The front door is flat, one function per step (in the style of librosa)::

    import festvis

    utt = festvis.read("guten_tag.pho")         # or festvis.synthesize("Guten Tag")
    curves = festvis.compute_curves(utt)        # alpha(t): 6 parameters per frame
    festvis.write_video(curves, "guten_tag.mp4")  # MP4 (with the audio), GIF or PNGs

with :func:`read_text`, :func:`load_head` and :func:`load_coarticulation`, the data types
(:class:`Utterance`, :class:`Segment`, :class:`Curves`, :class:`Target`,
:class:`RenderOptions`, :class:`EncoderSettings`) and :class:`FestvisError`, the base of
every error a user's input can cause.

Importing :mod:`festvis` is cheap: the names are resolved on first use (PEP 562), and
heavy libraries (OpenGL, ffmpeg, matplotlib) are imported only by the functions that
need them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    "read": "festvis.api",
    "read_text": "festvis.api",
    "compute_curves": "festvis.api",
    "write_video": "festvis.api",
    "synthesize": "festvis.api",
    "load_head": "festvis.api",
    "load_coarticulation": "festvis.api",
    "ReadOptions": "festvis.options",
    "Utterance": "festvis.segments",
    "Segment": "festvis.segments",
    "Curves": "festvis.curves",
    "Target": "festvis.visemes",
    "RenderOptions": "festvis.render",
    "EncoderSettings": "festvis.render",
    "RenderResult": "festvis.render",
    "FestvisError": "festvis.errors",
    "InputError": "festvis.errors",
    "UsageError": "festvis.errors",
}

__all__ = [  # noqa: RUF022 - in the order of _EXPORTS
    "__version__", "read", "read_text", "compute_curves", "write_video", "synthesize",
    "load_head", "load_coarticulation", "ReadOptions", "Utterance", "Segment", "Curves",
    "Target", "RenderOptions", "EncoderSettings", "RenderResult", "FestvisError",
    "InputError", "UsageError",
]

if TYPE_CHECKING:  # pragma: no cover
    from .api import (
        compute_curves,
        load_coarticulation,
        load_head,
        read,
        read_text,
        synthesize,
        write_video,
    )
    from .curves import Curves
    from .errors import FestvisError, InputError, UsageError
    from .options import ReadOptions
    from .render import EncoderSettings, RenderOptions, RenderResult
    from .segments import Segment, Utterance
    from .visemes import Target


def __getattr__(name: str) -> Any:
    """Import a front-door name on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'festvis' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
