"""Reading the photos: an (H, W, 3) uint8 RGB array, or a clear error naming the file."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError


def read_photo(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a photo as (H, W, 3) uint8 RGB (alpha dropped, grey expanded).

    The EXIF orientation tag is applied, so a camera's portrait photo comes out
    upright, as the annotation page shows it.

    Raises
    ------
    InputError
        If the file is missing or not an image.
    """
    from PIL import Image, ImageOps, UnidentifiedImageError

    p = Path(path)
    try:
        with Image.open(p) as im:
            im = ImageOps.exif_transpose(im)
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    except FileNotFoundError:
        raise InputError("no such photo", file=p) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a photo", file=p) from None
    except (UnidentifiedImageError, OSError) as exc:
        raise InputError(f"not an image festvis can read ({exc})", file=p) from None


def photo_size(path: str | os.PathLike[str]) -> tuple[int, int]:
    """(width, height) in pixels of a photo as :func:`read_photo` returns it (upright)."""
    h, w = read_photo(path).shape[:2]
    return int(w), int(h)
