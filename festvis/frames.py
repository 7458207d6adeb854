"""Frame rules: how many video frames an utterance has, when each is shown, which rates are valid.

The one owner of these rules; every stage (key-frame placement, curves, the video
writer, compare, fit, batch) calls it instead of keeping a copy.

- A frame rate is a finite number of frames per second with ``0 < fps <= MAX_FPS``
  (:func:`check_fps`); the error names the option as the caller knows it (``--fps`` on
  the command line, the column ``fps`` in a batch manifest).
- An utterance of ``D`` seconds has ``max(1, round(D * fps))`` frames (:func:`n_frames`),
  never none.
- Frame ``k`` (0-based) shows time ``k / fps`` seconds (:func:`frame_times`); the paper
  counts frames from 1.

Examples
--------
>>> from festvis.frames import n_frames, frame_times, infer_fps
>>> n_frames(1.02, 25.0)
26
>>> frame_times(0.12, 25.0)
array([0.  , 0.04, 0.08])
>>> round(infer_fps(frame_times(1.0, 100.0)), 6)
100.0
"""

from __future__ import annotations

import math
from fractions import Fraction
from numbers import Real

import numpy as np

from .errors import UsageError

#: The highest frame rate festvis accepts (frames/s): above any video rate, and above the
#: sampling rate of the articulographs whose recordings ``compare`` and ``fit`` read.
MAX_FPS = 1000.0

#: Tolerance (in frames) when turning times into frames.
FRAME_EPS = 1e-6


def fps_problem(fps: object) -> str | None:
    """Why ``fps`` is not a valid frame rate (one sentence without the option's name), or None.

    NaN, infinities, booleans and non-numbers are refused.
    """
    ok = isinstance(fps, Real | np.number) and not isinstance(fps, bool | np.bool_)
    if ok and 0 < float(fps) <= MAX_FPS:  # type: ignore[arg-type]
        return None
    shown = f"{float(fps):g}" if ok else repr(fps)  # type: ignore[arg-type]
    return f"frame rate must be more than 0 and at most {MAX_FPS:g} frames/s, not {shown}"


def check_fps(fps: float, option: str | None = None) -> float:
    """Return ``fps`` as a float, or raise :class:`UsageError` unless ``0 < fps <= MAX_FPS``.

    Parameters
    ----------
    fps
        Frame rate in frames/s.
    option
        How the caller names the setting (``"--fps"``, ``"column 'fps'"``); it leads
        the message.

    Examples
    --------
    >>> check_fps(25)
    25.0
    >>> try:
    ...     check_fps(0, "--fps")
    ... except UsageError as exc:
    ...     print(exc)
    --fps: frame rate must be more than 0 and at most 1000 frames/s, not 0
    """
    problem = fps_problem(fps)
    if problem is not None:
        raise UsageError(f"{option}: {problem}" if option else problem)
    return float(fps)


#: ffmpeg's names of frame rates (``-r ntsc``), as fractions.
FPS_NAMES = {"ntsc": Fraction(30000, 1001), "pal": Fraction(25), "film": Fraction(24),
             "ntsc-film": Fraction(24000, 1001), "qntsc": Fraction(30000, 1001),
             "qpal": Fraction(25)}


def parse_fps(text: str, *, check: bool = True, option: str = "--fps") -> float:
    """Read a frame rate as ffmpeg writes one: ``25``, ``29.97``, ``30000/1001``, ``ntsc``.

    A rational rate keeps its exact value: ``30000/1001`` is NTSC's 29.970029...
    frames/s (the video is written with that rate, see :func:`fps_fraction`), where
    ``29.97`` is 2997/100, as in ffmpeg. Checked by :func:`check_fps` unless ``check``
    is false (the command line checks the range later, naming the option, as for
    every number; ``inf`` and ``nan`` then pass through to that check).

    Raises
    ------
    UsageError
        For text that is not a number, a fraction or a name in :data:`FPS_NAMES`,
        or a rate out of range.

    Examples
    --------
    >>> parse_fps("30000/1001") == 30000 / 1001, parse_fps("pal")
    (True, 25.0)
    """
    s = str(text).strip().lower()
    if s.lstrip("+-") in ("inf", "infinity", "nan"):
        value: Fraction | float = float(s)      # a number, refused by the range check
    else:
        try:
            value = FPS_NAMES[s] if s in FPS_NAMES else Fraction(s)
        except (ValueError, ZeroDivisionError):
            raise UsageError(f"{option} {text!r}: expected frames per second as a number (25, "
                             f"29.97), a fraction (30000/1001) or {', '.join(FPS_NAMES)}"
                             ) from None
    return check_fps(float(value), option) if check else float(value)


def fps_fraction(fps: float) -> Fraction:
    """The exact rate behind a float frame rate, for the video container.

    ``30000/1001`` parsed to a float comes back as ``Fraction(30000, 1001)``, not as
    the binary fraction nor 2997/100; a decimal rate keeps its decimal value
    (``29.97`` -> 2997/100). The denominator is at most 1001 * 1000.
    """
    return Fraction(float(fps)).limit_denominator(1001 * 1000)


def fps_text(fps: float) -> str:
    """A frame rate as a person wrote it: ``25``, ``29.97``, ``30000/1001``."""
    frac = fps_fraction(fps)
    den = frac.denominator
    while den % 10 == 0:
        den //= 10
    while den % 2 == 0:
        den //= 2
    while den % 5 == 0:
        den //= 5
    return f"{float(fps):g}" if den == 1 else f"{frac.numerator}/{frac.denominator}"


def n_frames(duration: float, fps: float) -> int:
    """Number of video frames of ``duration`` seconds: ``max(1, round(duration * fps))``."""
    return max(1, round(duration * fps))


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame times ``k / fps`` in seconds of ``duration`` seconds, shape ``(n_frames,)``."""
    return np.arange(n_frames(duration, fps)) / float(fps)


def frame_of(t: float, fps: float, snap: str, last: int) -> int:
    """The frame showing time ``t`` (s): ``snap`` ``"floor"`` or ``"round"``, within 0..last."""
    x = t * fps
    k = math.floor(x + FRAME_EPS) if snap == "floor" else math.floor(x + 0.5)
    return min(max(k, 0), last)


def infer_fps(times: np.ndarray) -> float | None:
    """The frame rate of uniformly spaced times (s), or None if they are not uniform."""
    if len(times) < 2:
        return None
    d = np.diff(times)
    step = float(np.median(d))
    if step <= 0 or np.max(np.abs(d - step)) > 1e-3 * step + 1e-6:
        return None
    return 1.0 / step
