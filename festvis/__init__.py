"""festvis: a visual speech synthesizer driven by phone segmentations.

The pipeline (see ``DESIGN.md`` in the project's shared notes)::

    readers -> phonesets -> visemes -> model -> coarticulation -> render -> video

Importing :mod:`festvis` is cheap: heavy libraries (OpenGL, ffmpeg, matplotlib)
are imported only by the functions that need them.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
