"""Side-by-side frames: one rendered head per model in a labelled grid.

Pure image composition over uint8 RGB arrays; the rendering and the video
writing happen elsewhere (:mod:`festvis.compare.video`). Each cell carries the
model's name in a band at its top; a band under the grid shows the phone being
spoken, so the heads can be compared at the same sound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np

BAND_BG = (24, 24, 24)
BAND_FG = (240, 240, 240)


@dataclass(frozen=True)
class GridLayout:
    """Where the cells go: ``rows`` x ``cols`` cells of ``cell`` = (width, height) px.

    ``label_h`` is the height of each cell's name band, ``footer_h`` that of the
    phone band under the grid. :attr:`size` is the whole frame's (width, height),
    rounded up to even numbers as H.264 in yuv420p requires.
    """

    rows: int
    cols: int
    cell: tuple[int, int]
    label_h: int
    footer_h: int

    @property
    def size(self) -> tuple[int, int]:
        w = self.cols * self.cell[0]
        h = self.rows * (self.cell[1] + self.label_h) + self.footer_h
        return w + (w % 2), h + (h % 2)


def layout(n: int, cell: tuple[int, int], *, label_h: int | None = None,
           footer: bool = True) -> GridLayout:
    """Choose a grid for ``n`` heads: one row up to three, then as square as possible."""
    if n < 1:
        raise ValueError("a grid needs at least one cell")
    cols = n if n <= 3 else math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    lh = label_h if label_h is not None else max(14, cell[1] // 12)
    return GridLayout(rows, cols, (int(cell[0]), int(cell[1])), lh, lh if footer else 0)


@cache
def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # pragma: no cover - Pillow < 10.1
        return ImageFont.load_default()


def _text_band(width: int, height: int, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (width, height), BAND_BG)
    draw = ImageDraw.Draw(img)
    font = _font(max(8, int(height * 0.7)))
    box = draw.textbbox((0, 0), text, font=font)
    tw, th = box[2] - box[0], box[3] - box[1]
    draw.text(((width - tw) / 2 - box[0], (height - th) / 2 - box[1]), text, fill=BAND_FG,
              font=font)
    return np.asarray(img)


def compose(frames: Sequence[np.ndarray], labels: Sequence[str], grid: GridLayout,
            footer: str = "") -> np.ndarray:
    """Tile one frame per model into the grid, with name bands and a footer.

    Parameters
    ----------
    frames
        One (H, W, 3) uint8 image per model, H, W = ``grid.cell`` (height, width swapped:
        ``cell`` is (width, height)); views (a renderer's read-back buffer) will do:
        they are copied.
    labels
        The models' names, one per frame.
    footer
        Text for the band under the grid (the current phone), if the grid has one.

    Returns
    -------
    numpy.ndarray
        (grid.size[1], grid.size[0], 3) uint8, a fresh array.
    """
    cw, ch = grid.cell
    frames = [np.asarray(f) for f in frames]
    if len(frames) != len(labels):
        raise ValueError(f"{len(frames)} frames for {len(labels)} labels")
    for k, frame in enumerate(frames):
        if frame.shape[:2] != (ch, cw):
            raise ValueError(f"frame {k} is {frame.shape[1]}x{frame.shape[0]}, the grid's "
                             f"cells are {cw}x{ch}")
    # the bands are drawn once per video (:func:`_background`); a frame is a copy of them
    # with the cells and the footer put in
    out = _background(grid, tuple(labels)).copy()
    for k, frame in enumerate(frames):
        r, c = divmod(k, grid.cols)
        y0 = r * (ch + grid.label_h) + grid.label_h
        out[y0:y0 + ch, c * cw:(c + 1) * cw] = frame[..., :3]
    if grid.footer_h:
        y0 = grid.rows * (ch + grid.label_h)
        out[y0:y0 + grid.footer_h, :grid.cols * cw] = _band(grid.cols * cw, grid.footer_h,
                                                             footer)
    return out


@lru_cache(maxsize=4)
def _background(grid: GridLayout, labels: tuple[str, ...]) -> np.ndarray:
    """The grid without its pictures: the band colour everywhere and every cell's name band."""
    cw = grid.cell[0]
    width, height = grid.size
    out = np.empty((height, width, 3), np.uint8)
    out[:] = BAND_BG
    for k, label in enumerate(labels):
        r, c = divmod(k, grid.cols)
        y0 = r * (grid.cell[1] + grid.label_h)
        out[y0:y0 + grid.label_h, c * cw:(c + 1) * cw] = _band(cw, grid.label_h, label)
    out.setflags(write=False)
    return out


@cache
def _band(width: int, height: int, text: str) -> np.ndarray:
    band = _text_band(width, height, text)
    band.setflags(write=False)
    return band
