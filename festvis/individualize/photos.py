"""Reading the photos: an (H, W, 3) uint8 RGB array, or a clear error naming the file."""

from __future__ import annotations

import os

import numpy as np


def read_photo(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a photo as (H, W, 3) uint8 RGB (alpha dropped, grey expanded).

    The EXIF orientation tag is applied, so a camera's portrait photo comes out
    upright, as the annotation page shows it.

    Raises
    ------
    InputError
        If the file is missing or not an image.
    """
    from PIL import ImageOps

    from ..fileio import read_image

    return read_image(path, "photo", transform=ImageOps.exif_transpose)


def photo_size(path: str | os.PathLike[str]) -> tuple[int, int]:
    """(width, height) in pixels of a photo as :func:`read_photo` returns it (upright)."""
    h, w = read_photo(path).shape[:2]
    return int(w), int(h)
