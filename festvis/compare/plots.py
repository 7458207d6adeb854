"""Plots of a comparison: trajectories of every model over the phone segmentation.

One figure per family of quantities (the six parameters; the geometric measures
in mm), one panel per quantity with a line per model, the reference (if any)
dashed in black, the key-frame targets as markers, and below the panels a strip
with the phone segmentation and the key frames; with a recording, its waveform
above the panels (as Praat's editors show a sound over its TextGrid). The figure
widens with the utterance (:func:`figure_width`: Praat-like, a fixed time scale
rather than a fixed page), so a 15 s sentence keeps readable phone labels; a label
wider than its segment is left out rather than drawn over its neighbours. Written
as PNG and SVG with matplotlib's Agg canvas (no display, no pyplot state); the files are
deterministic (fixed SVG hash salt, no date metadata).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fileio import atomic_path

#: Line colours for the models (colour-blind safe, Okabe-Ito), cycled.
COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
           "#000000")


@dataclass(frozen=True)
class Series:
    """One model's (or the reference's) values over time.

    Attributes
    ----------
    label
        Legend label.
    times
        (T,) seconds.
    values
        Quantity name -> (T,) values.
    """

    label: str
    times: np.ndarray
    values: Mapping[str, np.ndarray]


@dataclass(frozen=True)
class KeyFrame:
    """A key frame (viseme target): time in s, viseme label, and target values."""

    time: float
    label: str
    values: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Span:
    """A phone segment: label, start and end in s, and whether it is a pause."""

    label: str
    start: float
    end: float
    pause: bool = False


#: Figure width: at least this many inches (a short word fills a page) ...
MIN_WIDTH_IN = 11.0
#: ... else this many inches per second of speech (a 80 ms phone gets 0.24 in: room for
#: its label at 8 pt) plus the margins ...
INCHES_PER_SECOND = 3.0
#: ... and at most this many (6600 px at 110 dpi: about 20 s at the full scale; longer
#: utterances are compressed and lose the labels that no longer fit).
MAX_WIDTH_IN = 60.0
#: Margins left and right of the panels, inches.
_MARGINS_IN = 0.9


def figure_width(duration_s: float) -> float:
    """Width of a comparison figure in inches for an utterance of ``duration_s`` seconds."""
    return float(min(MAX_WIDTH_IN, max(MIN_WIDTH_IN,
                                       _MARGINS_IN + INCHES_PER_SECOND * duration_s)))


def _figure(n_panels: int, width: float, wave: bool = False):
    from matplotlib.figure import Figure

    heights = ([0.6] if wave else []) + [1.0] * n_panels + [0.45]
    height = 1.55 * n_panels + 1.4 + (0.95 if wave else 0.0)
    fig = Figure(figsize=(width, height))
    # fixed margins (in inches, turned into fractions): constrained layout costs more than
    # drawing the figure, and these panels all have the same decorations
    fig.subplots_adjust(left=0.75 / width, right=1 - 0.15 / width, top=1 - 0.75 / height,
                        bottom=0.5 / height, hspace=0.12)
    axes = fig.subplots(len(heights), 1, sharex=True, gridspec_kw={"height_ratios": heights})
    return fig, axes


@dataclass(frozen=True)
class Wave:
    """A recording to draw above the panels: mono samples in [-1, 1] at ``rate`` Hz."""

    samples: np.ndarray
    rate: int


def _envelope(wave: Wave, columns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, lows, highs): the waveform's min and max per pixel column, as Praat draws it.

    Plotting every sample of a 15 s, 44.1 kHz recording would cost more than the whole
    figure; the min/max envelope at the figure's resolution looks the same.
    """
    x = np.asarray(wave.samples, dtype=float)
    n = len(x)
    columns = max(1, min(columns, n))
    edges = np.linspace(0, n, columns + 1).astype(int)
    lows = np.minimum.reduceat(x, edges[:-1]) if n else np.zeros(columns)
    highs = np.maximum.reduceat(x, edges[:-1]) if n else np.zeros(columns)
    times = (edges[:-1] + edges[1:]) / 2.0 / wave.rate
    return times, lows, highs


def _draw_wave(ax, wave: Wave, spans: Sequence[Span], width_in: float) -> None:
    times, lows, highs = _envelope(wave, int(width_in * 110))
    _boundaries(ax, spans, "0.85", 0.5)
    ax.fill_between(times, lows, highs, color="0.2", lw=0.4, step="mid")
    peak = float(max(np.max(np.abs(highs), initial=0), np.max(np.abs(lows), initial=0)))
    ax.set_ylim(-(peak or 1.0) * 1.05, (peak or 1.0) * 1.05)
    ax.set_yticks([])
    ax.set_ylabel("sound", fontsize=8, rotation=0, ha="right", va="center")


def _boundaries(ax, spans: Sequence[Span], color: str, lw: float) -> None:
    """Segment boundaries as one collection (one artist, not one line per segment)."""
    if not spans:
        return
    xs = [s.start for s in spans] + [spans[-1].end]
    ax.vlines(xs, 0, 1, transform=ax.get_xaxis_transform(), colors=color, lw=lw)
    for s in spans:
        if s.pause:
            ax.axvspan(s.start, s.end, color="0.9" if color == "0.5" else "0.95", lw=0)


#: Width of one character of a phone label at 8 pt, inches (DejaVu Sans averages 0.6 em).
_CHAR_IN = 8 / 72 * 0.62


def _draw_segments(ax, spans: Sequence[Span], keyframes: Sequence[KeyFrame],
                   inches_per_second: float) -> None:
    ax.set_ylim(0, 1)
    ax.set_yticks([])
    _boundaries(ax, spans, "0.5", 0.6)
    for s in spans:
        # a label wider than its segment would smear over its neighbours: leave it out
        if (s.end - s.start) * inches_per_second < len(s.label) * _CHAR_IN + 0.03:
            continue
        ax.text((s.start + s.end) / 2, 0.74, s.label, ha="center", va="center", fontsize=8,
                clip_on=True)
    shown = sorted({(k.time, k.label) for k in keyframes})
    if shown:
        ax.plot([t for t, _ in shown], [0.42] * len(shown), ls="none", marker="^",
                color="0.25", ms=4, clip_on=True)
    for j, (t, label) in enumerate(shown):
        # alternate two rows so that the labels of close key frames do not overlap
        ax.text(t, 0.02 if j % 2 == 0 else 0.17, label, ha="center", va="bottom",
                fontsize=5.5, color="0.25", clip_on=True)
    ax.set_ylabel("phones", fontsize=8, rotation=0, ha="right", va="center")
    ax.set_xlabel("time (s)")


def _draw_panel(ax, q: str, series: Sequence[Series], spans: Sequence[Span],
                keyframes: Sequence[KeyFrame], reference: Series | None, unit: str) -> None:
    """One quantity's panel: phone boundaries, every series, the reference, key frames.

    The y label is the quantity's name without its unit suffix, with the unit below.
    """
    _boundaries(ax, spans, "0.85", 0.5)
    for j, s in enumerate(series):
        if q in s.values:
            ax.plot(s.times, s.values[q], color=COLOURS[j % len(COLOURS)], lw=1.3,
                    label=s.label)
    if reference is not None and q in reference.values:
        ax.plot(reference.times, reference.values[q], color="black", lw=1.0, ls="--",
                label=reference.label)
    kt = [k.time for k in keyframes if q in k.values]
    kv = [k.values[q] for k in keyframes if q in k.values]
    if kt:
        ax.plot(kt, kv, ls="none", marker="o", ms=3.5, mfc="white", mec="0.2", mew=0.8,
                label="key frames", zorder=5)
    name = q.removesuffix(f"_{unit}") if unit else q
    ax.set_ylabel(f"{name}\n({unit})" if unit else name, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(axis="y", color="0.92", lw=0.5)


def _save_png_and_svg(fig, stem: Path) -> list[Path]:
    """Write ``fig`` to ``<stem>.png`` and ``<stem>.svg`` atomically, without dates.

    The PNG's ``Software`` and the SVG's ``Date`` metadata are left out so that the same
    plot gives the same bytes.
    """
    out = []
    for fmt, meta in (("png", {"Software": None}), ("svg", {"Date": None})):
        path = stem.with_suffix(f".{fmt}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=110, metadata=meta)
        out.append(path)
    return out


def plot_series(target_stem: str | os.PathLike[str], quantities: Sequence[str],
                series: Sequence[Series], spans: Sequence[Span], *,
                keyframes: Sequence[KeyFrame] = (), reference: Series | None = None,
                units: Mapping[str, str] | None = None, title: str = "",
                width: float | None = None, wave: Wave | None = None) -> list[Path]:
    """Plot the quantities of every series over the segmentation; write PNG and SVG.

    Parameters
    ----------
    target_stem
        Output path without suffix: ``<stem>.png`` and ``<stem>.svg`` are written.
    quantities
        The quantities, one panel each, top to bottom.
    series
        One per model.
    spans
        The phone segmentation.
    keyframes
        Targets; drawn as markers in every panel whose quantity they give, and in the strip.
    reference
        Drawn dashed in black where it has the quantity.
    units
        Quantity -> unit for the axis label.
    width
        Figure width in inches; default :func:`figure_width` of the utterance.
    wave
        The recording, drawn above the panels; ``None`` for none.

    Returns
    -------
    list of Path
        The PNG and the SVG.
    """
    import matplotlib

    matplotlib.rcParams["svg.hashsalt"] = "festvis"
    units = units or {}
    ends = [spans[-1].end] if spans else []
    ends += [float(s.times[-1]) for s in series if len(s.times)]
    t_end = max(ends, default=1.0)
    t_end = t_end if t_end > 0 else 1.0
    width = figure_width(t_end) if width is None else width
    fig, axes = _figure(len(quantities), width, wave is not None)
    if wave is not None:
        _draw_wave(axes[0], wave, spans, width)
        axes = axes[1:]
    for ax, q in zip(axes[:-1], quantities, strict=False):
        _draw_panel(ax, q, series, spans, keyframes, reference, units.get(q, ""))
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        top = fig.axes[0]
        top.legend(handles, labels, fontsize=7, ncols=min(len(labels), 6), loc="lower left",
                   bbox_to_anchor=(0, 1.02), frameon=False)
    panel_in = width - 0.75 - 0.15
    _draw_segments(axes[-1], spans, keyframes, panel_in / t_end)
    axes[-1].set_xlim(0, t_end)
    from matplotlib.ticker import MaxNLocator

    # a tick about every inch, as the figure widens (0.5 s steps at the full scale)
    axes[-1].xaxis.set_major_locator(MaxNLocator(nbins=max(6, int(panel_in)),
                                                 steps=[1, 2, 2.5, 5, 10]))
    if title:
        fig.suptitle(title, fontsize=10)
    return _save_png_and_svg(fig, Path(target_stem))
