"""Options: one table of limits, and the option groups as frozen dataclasses.

:data:`LIMITS` is the one table of what a numeric option may be. Two rules matter most
and have one owner each: the frame rate (:func:`festvis.frames.check_fps`) and the frame
size (:func:`parse_size`, plus :func:`video_size_problem` for H.264). Every caller (the
command line, a batch manifest, compare, the library) checks through them, and names the
option in its own vocabulary: ``--fps`` on the command line, ``column 'fps'`` in a
manifest, ``fps`` in the library.

:class:`ReadOptions`
    how an input segmentation is read (format, TextGrid tier, phone set, unknown phones);
:class:`CurveOptions`
    how the curves are computed (coarticulation model and settings, viseme map, fps);
:class:`VideoOptions`
    how a video is encoded (fps, H.264 quality, preset, threads).

(How frames look is :class:`festvis.render.RenderOptions`, checked against the same
table.) Each validates itself once, when it is built, and raises :class:`LimitError`
naming the field; the builders rename it for their caller: ``from_args(args)`` (the
command line: ``--fps``) and ``from_row(cells)`` (a batch manifest: ``column 'fps'``).

Examples
--------
>>> parse_size("640x480", "--size")
(640, 480)
>>> try:
...     parse_size("8x8", "column 'size'")
... except UsageError as exc:
...     print(exc)
column 'size': frame size must be WIDTHxHEIGHT in pixels, each from 16 to 8192, not '8x8'
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from dataclasses import dataclass
from numbers import Integral
from typing import Any

import numpy as np

from .errors import UsageError
from .frames import MAX_FPS, fps_problem


@dataclass(frozen=True)
class Limit:
    """The range of a numeric option: ``low <= value <= high`` (``low`` excluded if open)."""

    low: float
    high: float
    unit: str
    integer: bool = False
    open_low: bool = False

    def describe(self) -> str:
        """``"more than 0 and at most 1000 frames/s"`` or ``"from 16 to 8192 pixels"``."""
        if self.open_low:
            return f"more than {self.low:g} and at most {self.high:g} {self.unit}".rstrip()
        return f"from {self.low:g} to {self.high:g} {self.unit}".rstrip()


#: The one table of limits. Frame rates (``fps``, ``analysis_fps``) are checked by
#: :func:`festvis.frames.check_fps` against the same numbers.
LIMITS: dict[str, Limit] = {
    "fps": Limit(0.0, MAX_FPS, "frames/s", open_low=True),
    "analysis_fps": Limit(0.0, MAX_FPS, "frames/s", open_low=True),
    "size": Limit(16, 8192, "pixels", integer=True),  # each of width and height
    "crf": Limit(0, 51, "", integer=True),
    "threads": Limit(1, 64, "", integer=True),
    "samples": Limit(1, 16, "", integer=True),
    # the German rounding lead (festvis.coarticulation.rounding); "off" is also allowed
    "rounding_lead_ms": Limit(0, 1000, "ms"),
}

#: The spellings of "no rounding-lead limit" (the model's own anticipation), besides inf.
ROUNDING_LEAD_OFF = ("off", "inf")

_SIZE_TEXT = re.compile(r"\s*(\d+)\s*[xX×*]\s*(\d+)\s*")


class LimitError(UsageError):
    """An option outside :data:`LIMITS`; ``field`` names it, ``problem`` says why."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field, self.problem = field, problem

    def named(self, names: dict[str, str]) -> UsageError:
        """The same error naming the option as a caller knows it (``--fps``)."""
        return UsageError(f"{names.get(self.field, self.field)}: {self.problem}")


def limit_problem(field: str, value: Any) -> str | None:
    """Why ``value`` breaks the limit of ``field`` in :data:`LIMITS`, or None."""
    if field in ("fps", "analysis_fps"):
        return fps_problem(value)
    if field == "size":
        return size_problem(value)[1]
    lim = LIMITS[field]
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if number and (not lim.integer or float(value).is_integer()) and \
            lim.low <= value <= lim.high:
        return None
    kind = "a whole number" if lim.integer else "a number"
    return f"expected {kind} {lim.describe()}, not {value!r}"


def rounding_lead_problem(value: Any) -> tuple[float | None, str | None]:
    """Parse a rounding lead: ``(ms, None)`` or ``(None, why)``.

    A number of milliseconds from 0 to 1000 (as a number or as text, ``"30"``), or
    ``inf``, ``"inf"`` or ``"off"``: no limit (the coarticulation model's own
    anticipation), returned as ``inf``.
    """
    ms: Any = value
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ROUNDING_LEAD_OFF:
            return float("inf"), None
        try:
            ms = float(text)
        except ValueError:
            ms = value
        else:
            if not np.isfinite(ms):
                ms = value
    if isinstance(ms, float) and ms == float("inf"):
        return ms, None
    problem = limit_problem("rounding_lead_ms", ms)
    if problem is not None:
        return None, f"{problem.removesuffix(f', not {ms!r}')}, or off, not {value!r}"
    return float(ms), None


def check_limits(**values: Any) -> None:
    """Raise :class:`LimitError` for the first of ``field=value`` outside :data:`LIMITS`."""
    for field, value in values.items():
        if value is None:
            continue
        problem = (rounding_lead_problem(value)[1] if field == "rounding_lead_ms"
                   else limit_problem(field, value))
        if problem is not None:
            raise LimitError(field, problem)


#: The command line's names of the limited fields.
CLI_NAMES = {"fps": "--fps", "analysis_fps": "--analysis-fps", "size": "--size",
             "crf": "--crf", "threads": "--threads", "samples": "--samples",
             "rounding_lead_ms": "--rounding-lead"}


def manifest_names(fields: Sequence[str]) -> dict[str, str]:
    """A batch manifest's names of the fields: ``column 'fps'``."""
    return {f: f"column {f!r}" for f in fields}


def size_problem(value: Any) -> tuple[tuple[int, int] | None, str | None]:
    """Parse a frame size (``"640x480"`` or ``(640, 480)``): ``(size, None)`` or ``(None, why)``."""
    lim = LIMITS["size"]
    size = None
    if isinstance(value, str):
        m = _SIZE_TEXT.fullmatch(value)
        size = (int(m.group(1)), int(m.group(2))) if m else None
    elif isinstance(value, Sequence | np.ndarray) and len(value) == 2 and all(
            isinstance(v, Integral) and not isinstance(v, bool | np.bool_) for v in value):
        size = (int(value[0]), int(value[1]))
    if size is not None and all(lim.low <= n <= lim.high for n in size):
        return size, None
    if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str):
        shown = "x".join(str(v) for v in value)
    else:
        shown = repr(value)
    return None, (f"frame size must be WIDTHxHEIGHT in pixels, each from {lim.low:g} to "
                  f"{lim.high:g}, not {shown}")


def parse_size(value: Any, option: str = "size") -> tuple[int, int]:
    """The one frame-size rule: ``(width, height)`` in pixels, each from 16 to 8192.

    Raises
    ------
    UsageError
        Naming ``option`` as the caller knows it (``--size``, ``column 'size'``).
    """
    size, problem = size_problem(value)
    if size is None:
        raise UsageError(f"{option}: {problem}")
    return size


def video_size_problem(size: tuple[int, int]) -> str | None:
    """Why H.264 video (yuv420p) cannot have this frame size (odd sides), or None."""
    if size[0] % 2 or size[1] % 2:
        return (f"H.264 video (yuv420p) needs an even width and height, got "
                f"{size[0]}x{size[1]}")
    return None

#: What an unknown phone does: stop (``"error"``) or map it by its features (``"warn"``).
UNKNOWN_POLICIES = ("error", "warn")


@dataclass(frozen=True)
class ReadOptions:
    """How an input segmentation is read and mapped onto German SAMPA.

    Attributes
    ----------
    format
        A reader name (``"pho"``, ``"textgrid"`` ...); ``None`` sniffs it from the content.
    tier
        TextGrids: the phone tier's name (default: chosen by name).
    phoneset
        The labels' phone set (a file in ``lexicon/``); ``None`` detects it.
    unknown
        ``"error"`` (an unknown phone stops with an error) or ``"warn"`` (map it by its
        features and list it in the notes).
    """

    format: str | None = None
    tier: str | None = None
    phoneset: str | None = None
    unknown: str = "error"

    def __post_init__(self) -> None:
        if self.unknown not in UNKNOWN_POLICIES:
            raise UsageError(f"unknown={self.unknown!r}: expected one of "
                             f"{', '.join(UNKNOWN_POLICIES)}")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ReadOptions:
        """The options a command's ``--format``, ``--tier``, ``--phoneset``, ``--unknown`` give."""
        return cls(format=getattr(args, "format", None), tier=getattr(args, "tier", None),
                   phoneset=getattr(args, "phoneset", None),
                   unknown=getattr(args, "unknown", "error"))


@dataclass(frozen=True)
class CurveOptions:
    """How the curves are computed.

    Attributes
    ----------
    coarticulation
        Coarticulation model: a registry name (``spline``, ``cohen-massaro`` ...).
    params
        Its settings (``{"cutoff": 9}``).
    viseme_map
        A viseme map name (``default``, ``paper``) or a ``.toml`` file.
    fps
        Frame rate in frames/s (the one rule: :func:`festvis.frames.check_fps`).
    rounding_lead_ms
        The German rounding lead in ms (:mod:`festvis.coarticulation.rounding`), ``inf``
        for none (``"off"`` is read as ``inf``); ``None`` keeps the viseme map's
        ``context.rounding_lead_ms`` (50 ms in the shipped maps).

    Examples
    --------
    >>> CurveOptions(fps=30).fps
    30.0
    >>> import argparse
    >>> args = argparse.Namespace(coarticulation="spline", map="default", fps=0.0)
    >>> try:
    ...     CurveOptions.from_args(args)
    ... except UsageError as exc:
    ...     print(exc)
    --fps: frame rate must be more than 0 and at most 1000 frames/s, not 0
    """

    coarticulation: str = "cohen-massaro"
    params: dict[str, Any] | None = None
    viseme_map: str = "default"
    fps: float = 25.0
    rounding_lead_ms: float | None = None

    def __post_init__(self) -> None:
        check_limits(fps=self.fps, rounding_lead_ms=self.rounding_lead_ms)
        object.__setattr__(self, "fps", float(self.fps))
        if self.rounding_lead_ms is not None:
            object.__setattr__(self, "rounding_lead_ms",
                               rounding_lead_problem(self.rounding_lead_ms)[0])

    @classmethod
    def from_args(cls, args: argparse.Namespace,
                  params: dict[str, Any] | None = None) -> CurveOptions:
        """From ``--coarticulation``, ``--map``, ``--fps`` and ``--rounding-lead``; ``params``
        are the parsed ``--param`` settings (:func:`festvis.coarticulation.parse_params`)."""
        try:
            return cls(coarticulation=args.coarticulation, params=params or None,
                       viseme_map=args.map, fps=args.fps,
                       rounding_lead_ms=getattr(args, "rounding_lead", None))
        except LimitError as exc:
            raise exc.named(CLI_NAMES) from None

    @classmethod
    def from_row(cls, cells: dict[str, Any]) -> CurveOptions:
        """From a manifest row's resolved cells (``coarticulation``, ``viseme_map``, ``fps``)."""
        try:
            return cls(**{k: v for k, v in cells.items() if k in cls.__dataclass_fields__})
        except LimitError as exc:
            raise exc.named(manifest_names(list(cls.__dataclass_fields__))) from None


#: The x264 presets, fastest first.
PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower",
           "veryslow")


@dataclass(frozen=True)
class VideoOptions:
    """How a video is encoded.

    Attributes
    ----------
    fps
        Frames per second.
    crf
        H.264 quality, 0 (lossless) .. 51; 18 is visually lossless.
    preset
        x264 speed against size (:data:`PRESETS`).
    threads
        Encoder threads (``None``: from the number of cores; the bytes depend on the
        number, so the default, 1, gives the same file on every machine).
    """

    fps: float = 25.0
    crf: int = 18
    preset: str = "veryfast"
    threads: int | None = 1

    def __post_init__(self) -> None:
        check_limits(fps=self.fps, crf=self.crf, threads=self.threads)
        if self.preset not in PRESETS:
            raise LimitError("preset", f"expected one of {', '.join(PRESETS)}, "
                                       f"not {self.preset!r}")
        object.__setattr__(self, "fps", float(self.fps))

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> VideoOptions:
        """From ``--fps``, ``--crf``, ``--preset`` and ``--threads``."""
        try:
            return cls(fps=args.fps, crf=args.crf, preset=args.preset, threads=args.threads)
        except LimitError as exc:
            raise exc.named({**CLI_NAMES, "preset": "--preset"}) from None
