"""Individualized heads from a frontal and a profile photo (paper section 3).

One concept per module:

:mod:`~festvis.individualize.natural_neighbors`
    Sibson natural-neighbour coordinates in the plane.
:mod:`~festvis.individualize.dffd`
    Dirichlet free-form deformation: incremental (the paper's) and direct.
:mod:`~festvis.individualize.reference`
    The reference points (data: ``reference_points.toml``) and finding them on a model.
:mod:`~festvis.individualize.landmarks`
    The landmark file and its scaling to cm (origin at the nose root).
:mod:`~festvis.individualize.projections`
    Neutralizing, projecting and merging the frontal and profile projections.
:mod:`~festvis.individualize.texture`
    Frontal and cylindrical textures.
:mod:`~festvis.individualize.build`
    The whole path: :func:`individualize`.
:mod:`~festvis.individualize.synthetic`
    A synthetic person with known ground truth (tests, the README's example).
:mod:`~festvis.individualize.photos`
    Reading the photos.

Importing this package is cheap; the heavy modules load on use.
"""

from __future__ import annotations

__all__ = ["Options", "individualize"]


def __getattr__(name: str):
    if name in __all__:
        from . import build

        return getattr(build, name)
    raise AttributeError(name)
