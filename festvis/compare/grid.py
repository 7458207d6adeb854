"""Side-by-side frames: one rendered head per model in a labelled grid.

Pure image composition over uint8 RGB arrays (:func:`compose`) or yuv420p frames
as the encoder takes them (:func:`compose_yuv420p`, from cells the renderer converted
on the GPU); the rendering and the video writing happen elsewhere
(:mod:`festvis.compare.video`). Each cell carries the model's name in a band at its
top; a band under the grid shows the phone being spoken, so the heads can be
compared at the same sound.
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


def yuv_layout_ok(grid: GridLayout) -> bool:
    """Whether every cell and band of ``grid`` starts and ends on even rows and columns,
    so that a yuv420p frame can be put together from the cells' own planes (each 2x2
    chroma block inside one cell or band)."""
    return all(v % 2 == 0 for v in (*grid.cell, grid.label_h, grid.footer_h))


def compose_yuv420p(cells: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
                    labels: Sequence[str], grid: GridLayout, footer: str = "") -> np.ndarray:
    """:func:`compose` in yuv420p: the frame as :func:`festvis.render.yuv.rgb_to_yuv420p`
    of the composed RGB frame gives it, from each cell's (Y, Cb, Cr) planes.

    The bands are converted once (:func:`_background_yuv`, :func:`_band_yuv`); a grid
    whose sizes are not all even (:func:`yuv_layout_ok`) raises ValueError.

    Returns
    -------
    numpy.ndarray
        (H * 3 // 2, W) uint8 for the grid's (W, H) = ``grid.size``, a fresh array.
    """
    from ..render.yuv import yuv420p_planes

    if not yuv_layout_ok(grid):
        raise ValueError(f"a yuv420p grid needs even cell and band sizes, got {grid}")
    cw, ch = grid.cell
    if len(cells) != len(labels):
        raise ValueError(f"{len(cells)} frames for {len(labels)} labels")
    for k, planes in enumerate(cells):
        if tuple(p.shape for p in planes) != ((ch, cw), (ch // 2, cw // 2), (ch // 2, cw // 2)):
            raise ValueError(f"cell {k}'s planes are {[p.shape for p in planes]}, the grid's "
                             f"cells are {cw}x{ch}")
    out = _background_yuv(grid, tuple(labels)).copy()
    y_plane, cb, cr = yuv420p_planes(out, grid.size)
    for k, (py, pcb, pcr) in enumerate(cells):
        r, c = divmod(k, grid.cols)
        y0 = r * (ch + grid.label_h) + grid.label_h
        y_plane[y0:y0 + ch, c * cw:(c + 1) * cw] = py
        cb[y0 // 2:(y0 + ch) // 2, c * cw // 2:(c + 1) * cw // 2] = pcb
        cr[y0 // 2:(y0 + ch) // 2, c * cw // 2:(c + 1) * cw // 2] = pcr
    if grid.footer_h:
        y0 = grid.rows * (ch + grid.label_h)
        fy, fcb, fcr = _band_yuv(grid.cols * cw, grid.footer_h, footer)
        w = grid.cols * cw
        y_plane[y0:y0 + grid.footer_h, :w] = fy
        cb[y0 // 2:(y0 + grid.footer_h) // 2, :w // 2] = fcb
        cr[y0 // 2:(y0 + grid.footer_h) // 2, :w // 2] = fcr
    return out


@lru_cache(maxsize=4)
def _background_yuv(grid: GridLayout, labels: tuple[str, ...]) -> np.ndarray:
    from ..render.yuv import rgb_to_yuv420p

    out = rgb_to_yuv420p(_background(grid, labels))
    out.setflags(write=False)
    return out


@cache
def _band_yuv(width: int, height: int, text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from ..render.yuv import rgb_to_yuv420p, yuv420p_planes

    planes = yuv420p_planes(rgb_to_yuv420p(_band(width, height, text)), (width, height))
    for p in planes:
        p.setflags(write=False)
    return planes
