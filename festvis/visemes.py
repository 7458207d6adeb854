"""Viseme selection and key-frame placement: from phones in context to timed targets.

A *viseme map* (a TOML file in ``viseme_maps/``) says, as data, which corpus viseme
each canonical phone calls for in its context and where in the segment its key
frame lies:

- a vowel calls for its sustained viseme (``"a:"``, ``"@"``); a long vowel is held
  over a short span; a diphthong gives two targets (onset and offset vowel);
- a consonant calls for the viseme of the consonant in a symmetric vowel context
  ``ctx + C + ctx`` (``"aka"``, ``"utu"``, ``"9n9"``), the context class (a, i, u, 9)
  being that of a neighbouring vowel chosen by the map's policy; affricates give
  one target per part; phones missing from the corpus stand for their nearest
  corpus consonant; the glottal stop has no target (it takes its neighbours' shape);
- a pause calls for the rest position ``"_"``, held away from its edges.

:func:`place_targets` does this without a model (pure: segments in, targets out);
:func:`select_targets` also attaches each target's articulatory parameters
(``alpha``, from the model's corpus visemes).

Times are in seconds. Frame ``k`` shows time ``k / fps`` (0-based); the paper counts
frames from 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import cache
from itertools import pairwise
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError, ModelError, UnknownPhoneError, UsageError
from .fileio import read_toml
from .resources import available, data_dir
from .segments import Segment, Utterance

if TYPE_CHECKING:  # pragma: no cover
    from .model import ArticulatoryModel

#: The vowel context classes of the corpus (/a_a/, /i_i/, /u_u/, /œ_œ/).
CONTEXT_CLASSES = ("a", "i", "u", "9")
#: Consonants recorded in the corpus, each in the four contexts.
CORPUS_CONSONANTS = ("b", "p", "d", "t", "g", "k", "f", "v", "s", "S", "h", "Z", "j", "C", "x",
                     "l", "R", "m", "n", "N")
#: Sustained vowels recorded in the corpus.
CORPUS_VOWELS = ("a", "I", "O", "U", "E", "Y", "9", "a:", "i:", "u:", "e:", "E:", "o:", "2:",
                 "y:", "@", "6")
#: The rest position's viseme label.
REST = "_"

SNAP_MODES = ("floor", "round", "none")
POLICIES = ("following", "preceding", "nearest", "both")
FALLBACKS = ("nearest", "following", "preceding")
ALIGNS = ("end", "start", "centre")

_EPS = 1e-6  # tolerance (in frames) when turning times into frames


# ---------------------------------------------------------------------------
# the map
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class VowelRule:
    """A vowel's sustained viseme and the context class it gives a neighbouring consonant.

    Attributes
    ----------
    viseme
        Corpus viseme label (a sustained vowel).
    anticipatory_class
        Class used for a consonant *before* this vowel.
    carryover_class
        Class used for a consonant *after* this vowel.
    long
        Long vowels are held over a span (see :class:`Placement`).
    """

    viseme: str
    anticipatory_class: str
    carryover_class: str
    long: bool = False


@dataclass(frozen=True)
class ConsonantRule:
    """How a consonant maps onto the corpus.

    Attributes
    ----------
    parts
        Corpus consonants it is realised as, one target each (two for affricates;
        the nearest corpus consonant for a phone missing from the corpus).
    shape
        ``"corpus"`` (targets ``ctx + part + ctx``) or ``"context"`` (no target of
        its own: it takes its neighbours' shape, as the glottal stop).
    hold
        ``None`` (a key frame at the placement's position), or one ``(start, end)``
        span per part, as fractions of the segment (0 onset, 1 offset), over which
        the part's target is *held*: the occlusion of a stop or nasal (the lips
        stay closed from the onset to the release of p, b, m), the constriction
        of a fricative. Every coarticulation model keeps a held target over its
        whole span (interpolators get a knot at every frame of it, dominance
        models take tau = 0 inside it), so the closure shows in every video frame
        of the segment at any frame rate.
    """

    parts: tuple[str, ...]
    shape: str = "corpus"
    hold: tuple[tuple[float, float], ...] | None = None


@dataclass(frozen=True)
class Placement:
    """Where key frames go; positions are fractions of the segment (0 onset, 1 offset).

    Holds and margins are in seconds unless the ``*_frames`` variant is set, which
    counts frame intervals at the requested frame rate.
    """

    snap: str = "none"
    vowel: float = 0.5
    long_vowel_hold: float | None = 0.04
    long_vowel_hold_frames: int | None = None
    long_vowel_hold_align: str = "centre"
    diphthong: tuple[float, float] = (0.25, 0.75)
    consonant: float = 0.5
    consonant_both: tuple[float, float] = (0.25, 0.75)
    affricate: tuple[float, float] = (0.25, 0.75)
    pause_margin: float | None = 0.12
    pause_margin_frames: int | None = None

    def hold_seconds(self, fps: float) -> float:
        """Long-vowel hold in seconds at ``fps``."""
        if self.long_vowel_hold_frames is not None:
            return self.long_vowel_hold_frames / fps
        return float(self.long_vowel_hold or 0.0)

    def hold_frames(self, fps: float) -> int:
        """Long-vowel hold in frame intervals at ``fps``."""
        if self.long_vowel_hold_frames is not None:
            return self.long_vowel_hold_frames
        return round((self.long_vowel_hold or 0.0) * fps)

    def margin_seconds(self, fps: float) -> float:
        """Pause margin in seconds at ``fps``."""
        if self.pause_margin_frames is not None:
            return self.pause_margin_frames / fps
        return float(self.pause_margin or 0.0)

    def margin_frames(self, fps: float) -> int:
        """Pause margin in frames at ``fps``."""
        if self.pause_margin_frames is not None:
            return self.pause_margin_frames
        return round((self.pause_margin or 0.0) * fps)


@dataclass(frozen=True)
class ContextPolicy:
    """Which neighbouring vowel gives a consonant its context class.

    Attributes
    ----------
    policy
        ``"following"``, ``"preceding"``, ``"nearest"`` or ``"both"``.
    reach
        Most consonants allowed between the consonant and the vowel (``-1``: any).
    fallback
        Where no vowel is within reach: ``"nearest"``, ``"following"`` or
        ``"preceding"`` vowel between the surrounding pauses, ignoring reach.
    isolated
        Class for a consonant with no vowel between the pauses around it.
    """

    policy: str = "following"
    reach: int = -1
    fallback: str = "preceding"
    isolated: str = "a"


@dataclass(frozen=True)
class VisemeMap:
    """A loaded viseme map (see ``viseme_maps/*.toml``)."""

    name: str
    description: str
    path: Path | None
    placement: Placement
    context: ContextPolicy
    vowels: dict[str, VowelRule]
    diphthongs: dict[str, tuple[str, str]]
    consonants: dict[str, ConsonantRule]
    pauses: dict[str, str]

    def kind(self, phone: str) -> str | None:
        """``"vowel"``, ``"diphthong"``, ``"consonant"``, ``"pause"`` or ``None`` if unmapped."""
        if phone in self.pauses:
            return "pause"
        if phone in self.vowels:
            return "vowel"
        if phone in self.diphthongs:
            return "diphthong"
        if phone in self.consonants:
            return "consonant"
        return None

    def phones(self) -> list[str]:
        """Every phone the map has a rule for."""
        return [*self.pauses, *self.vowels, *self.diphthongs, *self.consonants]

    def visemes(self) -> set[str]:
        """Every corpus viseme label the map can call for."""
        out = {*self.pauses.values(), *(v.viseme for v in self.vowels.values())}
        for rule in self.consonants.values():
            if rule.shape == "corpus":
                out.update(c + p + c for p in rule.parts for c in CONTEXT_CLASSES)
        return out


def _positions(value: Any, name: str, where: str, n: int) -> tuple[float, ...]:
    vals = value if isinstance(value, list) else [value]
    if len(vals) != n or not all(isinstance(v, int | float) and 0 <= v <= 1 for v in vals):
        what = "a number" if n == 1 else f"a list of {n} numbers"
        raise InputError(f"placement.{name} must be {what} between 0 and 1, not {value!r}",
                         file=where)
    if n > 1 and any(b < a for a, b in pairwise(vals)):
        raise InputError(f"placement.{name} must be in increasing order, not {value!r}",
                         file=where)
    return tuple(float(v) for v in vals)


def _parse_placement(raw: dict[str, Any], where: str) -> Placement:
    known = {f for f in Placement.__dataclass_fields__}
    for key in raw:
        if key not in known:
            raise InputError(f"unknown placement setting {key!r}; expected one of "
                             + ", ".join(sorted(known)), file=where)
    p = Placement()
    snap = raw.get("snap", p.snap)
    if snap not in SNAP_MODES:
        raise InputError(f"placement.snap must be one of {SNAP_MODES}, not {snap!r}", file=where)
    align = raw.get("long_vowel_hold_align", p.long_vowel_hold_align)
    if align not in ALIGNS:
        raise InputError(f"placement.long_vowel_hold_align must be one of {ALIGNS}, "
                         f"not {align!r}", file=where)

    def nonneg(key: str, integer: bool) -> Any:
        value = raw.get(key)
        if value is None:
            return None
        ok = isinstance(value, int) if integer else isinstance(value, int | float)
        if not ok or isinstance(value, bool) or value < 0:
            kind = "a whole number" if integer else "a number of seconds"
            raise InputError(f"placement.{key} must be {kind} >= 0, not {value!r}", file=where)
        return value

    hold_s, hold_f = nonneg("long_vowel_hold", False), nonneg("long_vowel_hold_frames", True)
    margin_s, margin_f = nonneg("pause_margin", False), nonneg("pause_margin_frames", True)
    for a, b in (("long_vowel_hold", hold_s), ("pause_margin", margin_s)):
        if b is not None and raw.get(f"{a}_frames") is not None:
            raise InputError(f"give placement.{a} or placement.{a}_frames, not both", file=where)
    return Placement(
        snap=snap,
        vowel=_positions(raw.get("vowel", p.vowel), "vowel", where, 1)[0],
        long_vowel_hold=(float(hold_s) if hold_s is not None
                         else (None if hold_f is not None else p.long_vowel_hold)),
        long_vowel_hold_frames=hold_f,
        long_vowel_hold_align=align,
        diphthong=_positions(raw.get("diphthong", list(p.diphthong)), "diphthong", where, 2),
        consonant=_positions(raw.get("consonant", p.consonant), "consonant", where, 1)[0],
        consonant_both=_positions(raw.get("consonant_both", list(p.consonant_both)),
                                  "consonant_both", where, 2),
        affricate=_positions(raw.get("affricate", list(p.affricate)), "affricate", where, 2),
        pause_margin=(float(margin_s) if margin_s is not None
                      else (None if margin_f is not None else p.pause_margin)),
        pause_margin_frames=margin_f,
    )


def _parse_context(raw: dict[str, Any], where: str) -> ContextPolicy:
    c = ContextPolicy()
    policy = raw.get("policy", c.policy)
    if policy not in POLICIES:
        raise InputError(f"context.policy must be one of {POLICIES}, not {policy!r}", file=where)
    fallback = raw.get("fallback", c.fallback)
    if fallback not in FALLBACKS:
        raise InputError(f"context.fallback must be one of {FALLBACKS}, not {fallback!r}",
                         file=where)
    reach = raw.get("reach", c.reach)
    if not isinstance(reach, int) or isinstance(reach, bool) or reach < -1:
        raise InputError(f"context.reach must be a whole number >= -1, not {reach!r}", file=where)
    isolated = raw.get("isolated", c.isolated)
    if isolated not in CONTEXT_CLASSES:
        raise InputError(f"context.isolated must be one of {CONTEXT_CLASSES}, not {isolated!r}",
                         file=where)
    return ContextPolicy(policy=policy, reach=reach, fallback=fallback, isolated=isolated)


def _check_class(value: Any, phone: str, where: str) -> str:
    if value not in CONTEXT_CLASSES:
        raise InputError(f"vowel {phone!r}: context class must be one of {CONTEXT_CLASSES}, "
                         f"not {value!r}", file=where)
    return value


def _parse_hold(value: Any, phone: str, n_parts: int, shape: str,
                where: str) -> tuple[tuple[float, float], ...] | None:
    """A consonant's ``hold``: ``[x0, x1]`` (one part) or one such span per part."""
    if value is None:
        return None
    if shape != "corpus":
        raise InputError(f"consonant {phone!r}: a hold needs a corpus shape", file=where)
    spans = value if n_parts > 1 else [value]
    ok = isinstance(spans, list) and len(spans) == n_parts and all(
        isinstance(sp, list) and len(sp) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) and 0 <= x <= 1
                for x in sp) and sp[0] <= sp[1] for sp in spans)
    if ok and any(b[0] < a[1] for a, b in pairwise(spans)):
        ok = False
    if not ok:
        shown = "[start, end]" if n_parts == 1 else "[[start, end], [start, end]] (one per part)"
        raise InputError(f"consonant {phone!r}: hold must be {shown}, fractions of the "
                         f"segment from 0 to 1 in increasing order, not {value!r}", file=where)
    return tuple((float(a), float(b)) for a, b in spans)


def parse_viseme_map(data: dict[str, Any], *, name: str | None = None,
                     path: Path | None = None) -> VisemeMap:
    """Build a :class:`VisemeMap` from the parsed TOML ``data``; errors name ``path``."""
    where = str(path) if path is not None else f"<viseme map {name}>"
    vowels: dict[str, VowelRule] = {}
    for phone, rule in data.get("vowels", {}).items():
        if not isinstance(rule, dict) or not isinstance(rule.get("viseme"), str):
            raise InputError(f"vowel {phone!r} needs a table with a 'viseme' label", file=where)
        both = rule.get("class")
        ant = rule.get("anticipatory_class", both)
        car = rule.get("carryover_class", both)
        if ant is None or car is None:
            raise InputError(f"vowel {phone!r} needs 'class' (or 'anticipatory_class' and "
                             "'carryover_class')", file=where)
        vowels[phone] = VowelRule(rule["viseme"], _check_class(ant, phone, where),
                                  _check_class(car, phone, where), bool(rule.get("long", False)))
    diphthongs: dict[str, tuple[str, str]] = {}
    for phone, parts in data.get("diphthongs", {}).items():
        if (not isinstance(parts, list) or len(parts) != 2
                or not all(p in vowels for p in parts)):
            raise InputError(f"diphthong {phone!r} must list two vowels of [vowels], "
                             f"not {parts!r}", file=where)
        diphthongs[phone] = (parts[0], parts[1])
    consonants: dict[str, ConsonantRule] = {}
    for phone, rule in data.get("consonants", {}).items():
        if not isinstance(rule, dict):
            raise InputError(f"consonant {phone!r} needs a table ({{}} for a corpus consonant)",
                             file=where)
        shape = rule.get("shape", "corpus")
        if shape not in ("corpus", "context"):
            raise InputError(f"consonant {phone!r}: shape must be 'corpus' or 'context'",
                             file=where)
        if "parts" in rule:
            parts = rule["parts"]
        elif "as" in rule:
            parts = [rule["as"]]
        else:
            parts = [phone]
        if shape == "corpus":
            bad = [p for p in parts if p not in CORPUS_CONSONANTS]
            if not isinstance(parts, list) or not 1 <= len(parts) <= 2 or bad:
                raise InputError(f"consonant {phone!r}: {parts!r} is not one or two corpus "
                                 f"consonants ({' '.join(CORPUS_CONSONANTS)})", file=where)
        hold = _parse_hold(rule.get("hold"), phone, len(parts), shape, where)
        consonants[phone] = ConsonantRule(tuple(parts) if shape == "corpus" else (), shape,
                                          hold)
    pauses: dict[str, str] = {}
    for phone, rule in data.get("pauses", {"_": {"viseme": REST}}).items():
        pauses[phone] = rule.get("viseme", REST) if isinstance(rule, dict) else REST
    for phone in set(vowels) & set(consonants):
        raise InputError(f"phone {phone!r} is both a vowel and a consonant", file=where)
    return VisemeMap(
        name=str(data.get("name", name or (path.stem if path else "?"))),
        description=str(data.get("description", "")),
        path=path,
        placement=_parse_placement(data.get("placement", {}), where),
        context=_parse_context(data.get("context", {}), where),
        vowels=vowels, diphthongs=diphthongs, consonants=consonants, pauses=pauses,
    )


@cache
def _load_path(path: Path, mtime: float) -> VisemeMap:
    data = read_toml(path, "a TOML viseme map")
    return parse_viseme_map(data, name=path.stem, path=path)


def load_viseme_map(name: str | Path | VisemeMap = "default") -> VisemeMap:
    """Load a viseme map by name (``"default"``, ``"paper"``) or from a TOML file.

    Parameters
    ----------
    name
        A shipped map's name (``viseme_maps/<name>.toml``), a path to a ``.toml``
        file, or an already loaded :class:`VisemeMap` (returned as is).

    Raises
    ------
    UsageError
        If there is no map of that name.
    InputError
        If the file is not a valid viseme map (the message names the file).
    """
    if isinstance(name, VisemeMap):
        return name
    text = str(name)
    candidate = Path(text)
    if text.endswith(".toml") or candidate.is_file() or "/" in text:
        if not candidate.is_file():
            raise InputError("no such viseme map file", file=candidate)
        path = candidate.resolve()
    else:
        path = data_dir("viseme_maps") / f"{text}.toml"
        if not path.is_file():
            raise UsageError(f"no viseme map named {text!r}; available: "
                             + ", ".join(available("viseme_maps")))
    return _load_path(path, path.stat().st_mtime)


# ---------------------------------------------------------------------------
# targets
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Target:
    """One key frame (or held span) of the articulation: which viseme, when.

    Attributes
    ----------
    time
        Key time in seconds (start of the hold for held targets).
    viseme
        Corpus viseme label: ``"a:"``, ``"utu"``, ``"_"``.
    phone
        Canonical phone of the segment it belongs to (``"pf"``, ``"aI"``, ``"t"``).
    segment
        Index of that segment in the utterance.
    role
        ``"vowel"``, ``"long-vowel"``, ``"diphthong"``, ``"consonant"``, ``"pause"``,
        or ``"rest"`` (the rest position for an utterance with no other target).
    end
        End of the hold in seconds (``== time`` for a key frame that is not held).
    part
        The corpus phone this target realises: the diphthong's or affricate's part,
        the corpus stand-in of a phone missing from the corpus, else ``phone``.
    context
        The vowel context class (a, i, u, 9) of a consonant target, else ``None``.
    knots
        Key-frame times in seconds: ``(time,)``, or the knots of a hold (evenly
        spaced at most a frame apart for vowels and pauses; for a consonant hold,
        its two ends and every video frame between them; every frame of a
        snapped hold).
    frames
        ``(first, last)`` video frame of the key frame(s) when the map snaps to
        frames, else ``None``.
    alpha
        The viseme's six articulatory parameters (``None`` until attached).
    """

    time: float
    viseme: str
    phone: str
    segment: int
    role: str
    end: float = math.nan
    part: str = ""
    context: str | None = None
    knots: tuple[float, ...] = ()
    frames: tuple[int, int] | None = None
    alpha: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if math.isnan(self.end):
            object.__setattr__(self, "end", self.time)
        if not self.part:
            object.__setattr__(self, "part", self.phone)
        if not self.knots:
            knots = (self.time,) if self.end == self.time else (self.time, self.end)
            object.__setattr__(self, "knots", knots)

    @property
    def label(self) -> str:
        """The viseme as written in the paper: ``/utu/`` for a consonant, else the label."""
        return f"/{self.viseme}/" if self.context is not None else self.viseme

    @property
    def held(self) -> bool:
        """True for a target held over a span."""
        return self.end > self.time

    @property
    def centre(self) -> float:
        """Middle of the key span in seconds."""
        return 0.5 * (self.time + self.end)


#: The highest frame rate festvis accepts (frames/s).
MAX_FPS = 10000.0


def check_fps(fps: float, option: str | None = None) -> float:
    """Return ``fps`` as a float, or raise :class:`UsageError` unless ``0 < fps <= MAX_FPS``.

    ``option`` names the command's option in the message (``"--fps"``). NaN,
    infinities and booleans are refused.
    """
    ok = not isinstance(fps, bool) and isinstance(fps, (int, float, np.number))
    if not ok or not 0 < float(fps) <= MAX_FPS:
        shown = f"{fps:g}" if ok else repr(fps)
        where = f"{option}: " if option else ""
        raise UsageError(f"{where}frame rate must be more than 0 and at most {MAX_FPS:g} "
                         f"frames/s, not {shown}")
    return float(fps)


#: ffmpeg's names of frame rates (``-r ntsc``), as fractions.
FPS_NAMES = {"ntsc": Fraction(30000, 1001), "pal": Fraction(25), "film": Fraction(24),
             "ntsc-film": Fraction(24000, 1001), "qntsc": Fraction(30000, 1001),
             "qpal": Fraction(25)}


def parse_fps(text: str, *, check: bool = True) -> float:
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
    """
    s = str(text).strip().lower()
    if s.lstrip("+-") in ("inf", "infinity", "nan"):
        value: Fraction | float = float(s)      # a number, refused by the range check
    else:
        try:
            value = FPS_NAMES[s] if s in FPS_NAMES else Fraction(s)
        except (ValueError, ZeroDivisionError):
            raise UsageError(f"--fps {text!r}: expected frames per second as a number (25, "
                             f"29.97), a fraction (30000/1001) or {', '.join(FPS_NAMES)}"
                             ) from None
    return check_fps(float(value), "--fps") if check else float(value)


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
    """Number of video frames of an utterance: ``max(1, round(duration * fps))``."""
    return max(1, round(duration * fps))


def _frame_of(t: float, fps: float, snap: str, last: int) -> int:
    x = t * fps
    k = math.floor(x + _EPS) if snap == "floor" else math.floor(x + 0.5)
    return min(max(k, 0), last)


@dataclass
class _Vowel:
    index: int
    anticipatory: str  # class for a consonant before it
    carryover: str  # class for a consonant after it


def _segment_phone(utt: Utterance, seg: Segment, vmap: VisemeMap) -> tuple[str, str]:
    if seg.phone is None:
        raise InputError(f"phone {seg.label!r} has no canonical phone yet "
                         "(apply festvis.phonesets.canonicalize first)",
                         file=utt.source, line=seg.line)
    kind = vmap.kind(seg.phone)
    if kind is None:
        raise UnknownPhoneError(f"viseme map {vmap.name!r} has no rule for phone "
                                f"{seg.phone!r} (label {seg.label!r})",
                                file=utt.source, line=seg.line)
    return seg.phone, kind


def _neighbour_vowels(kinds: list[str], phones: list[str], vowel_info: dict[int, _Vowel],
                      vmap: VisemeMap, step: int) -> list[tuple[_Vowel | None, int]]:
    """For every segment: the nearest vowel in direction ``step`` before a pause, and how
    many corpus consonants lie between (the glottal stop is transparent). One pass."""
    n = len(kinds)
    out: list[tuple[_Vowel | None, int]] = [(None, 0)] * n
    order = range(n) if step < 0 else range(n - 1, -1, -1)
    vowel: _Vowel | None = None
    count = 0
    for j in order:  # walking against ``step``: what lies in direction ``step`` of j
        out[j] = (vowel, count)
        if kinds[j] == "pause":
            vowel, count = None, 0
        elif j in vowel_info:
            vowel, count = vowel_info[j], 0
        elif vmap.consonants[phones[j]].shape == "corpus":
            count += 1
    return out


def _contexts(i: int, prev_next: tuple[tuple[_Vowel | None, int], tuple[_Vowel | None, int]],
              segs: Sequence[Segment], vmap: VisemeMap) -> list[str]:
    """The context class(es) of consonant ``i``: one, or two (preceding, following)."""
    ctx = vmap.context
    (prev, n_prev), (nxt, n_next) = prev_next

    def within(v: _Vowel | None, n: int) -> bool:
        return v is not None and (ctx.reach < 0 or n <= ctx.reach)

    p_ok, n_ok = within(prev, n_prev), within(nxt, n_next)
    p_cls = prev.carryover if prev is not None else None
    n_cls = nxt.anticipatory if nxt is not None else None

    def nearest(p_on: bool, n_on: bool) -> str | None:
        if p_on and n_on:
            centre = 0.5 * (segs[i].start + segs[i].end)
            d_prev = centre - segs[prev.index].end  # type: ignore[union-attr]
            d_next = segs[nxt.index].start - centre  # type: ignore[union-attr]
            return p_cls if d_prev < d_next else n_cls
        return p_cls if p_on else (n_cls if n_on else None)

    chosen: list[str | None]
    if ctx.policy == "both":
        chosen = [c for c, ok in ((p_cls, p_ok), (n_cls, n_ok)) if ok]
    elif ctx.policy == "following":
        chosen = [n_cls if n_ok else (p_cls if p_ok else None)]
    elif ctx.policy == "preceding":
        chosen = [p_cls if p_ok else (n_cls if n_ok else None)]
    else:
        chosen = [nearest(p_ok, n_ok)]
    chosen = [c for c in chosen if c is not None]
    if chosen:
        return chosen  # type: ignore[return-value]
    has_p, has_n = prev is not None, nxt is not None
    if ctx.fallback == "following":
        fb = n_cls if has_n else p_cls
    elif ctx.fallback == "preceding":
        fb = p_cls if has_p else n_cls
    else:
        fb = nearest(has_p, has_n)
    return [fb if fb is not None else ctx.isolated]


def place_targets(utt: Utterance, vmap: str | Path | VisemeMap = "default",
                  fps: float = 25.0) -> list[Target]:
    """Choose the corpus visemes of an utterance and place their key frames.

    Parameters
    ----------
    utt
        A canonicalized utterance (every ``Segment.phone`` set).
    vmap
        Viseme map (name, path or loaded map).
    fps
        Video frame rate in frames/s; used when the map snaps key frames to frames
        and for holds and margins given in frames.

    Returns
    -------
    list of Target
        In time order, ``alpha`` not set. Never empty: an utterance with no target
        (no segments, or glottal stops only) gets the rest position at its centre.

    Raises
    ------
    UnknownPhoneError
        A phone the map has no rule for (names the file and line).
    """
    vmap = load_viseme_map(vmap)
    check_fps(fps)
    pl = vmap.placement
    segs = utt.segments
    last = n_frames(utt.duration, fps) - 1
    snapped = pl.snap != "none"
    phones, kinds = [], []
    for seg in segs:
        ph, kind = _segment_phone(utt, seg, vmap)
        phones.append(ph)
        kinds.append(kind)

    vowel_info: dict[int, _Vowel] = {}
    for i, (ph, kind) in enumerate(zip(phones, kinds, strict=True)):
        if kind == "vowel":
            r = vmap.vowels[ph]
            vowel_info[i] = _Vowel(i, r.anticipatory_class, r.carryover_class)
        elif kind == "diphthong":
            on, off = (vmap.vowels[p] for p in vmap.diphthongs[ph])
            vowel_info[i] = _Vowel(i, on.anticipatory_class, off.carryover_class)

    before = _neighbour_vowels(kinds, phones, vowel_info, vmap, -1)
    after = _neighbour_vowels(kinds, phones, vowel_info, vmap, +1)

    def point(t: float) -> tuple[float, tuple[int, int] | None]:
        if not snapped:
            return t, None
        k = _frame_of(t, fps, pl.snap, last)
        return k / fps, (k, k)

    def span(t0: float, t1: float, centre: float | None = None) -> dict[str, Any]:
        """A hold from t0 to t1 (seconds; exact times); ``centre`` if it is empty."""
        if t1 <= t0:
            t, fr = point(0.5 * (t0 + t1) if centre is None else centre)
            return {"time": t, "end": t, "frames": fr}
        n = max(2, math.ceil((t1 - t0) * fps - _EPS) + 1)
        knots = tuple(float(x) for x in np.linspace(t0, t1, n))
        return {"time": t0, "end": t1, "knots": knots}

    def frame_span(k0: int, k1: int) -> dict[str, Any]:
        k0, k1 = max(0, k0), min(last, k1)
        if k1 < k0:
            k0 = k1 = min(max(k0, 0), last)
        return {"time": k0 / fps, "end": k1 / fps,
                "knots": tuple(k / fps for k in range(k0, k1 + 1)), "frames": (k0, k1)}

    def held(t0: float, t1: float) -> dict[str, Any]:
        """A consonant hold from t0 to t1 (s): exact, or the frames within it if snapped.

        The knots of an exact hold are its ends and every video frame between them,
        so that interpolating models (spline, pchip, linear) pass through the
        target at each frame of the hold, not only at evenly spaced knots that
        a spline may bend away from between them.
        """
        if not snapped:
            if t1 <= t0:
                return span(t0, t1)
            k = np.arange(math.floor(t0 * fps) + 1, math.ceil(t1 * fps)) / fps
            inner = [float(x) for x in k if t0 + 1e-4 < x < t1 - 1e-4]
            return {"time": t0, "end": t1, "knots": (t0, *inner, t1)}
        k0 = math.ceil(t0 * fps - _EPS)
        k1 = min(math.floor(t1 * fps + _EPS), last)
        if k1 < k0:  # no frame inside: the frame nearest the centre
            k0 = k1 = _frame_of(0.5 * (t0 + t1), fps, pl.snap, last)
        return frame_span(k0, k1)

    targets: list[Target] = []
    for i, seg in enumerate(segs):
        ph, kind = phones[i], kinds[i]
        at = seg.start
        dur = seg.end - seg.start

        def pos(x: float, seg_start: float = at, seg_dur: float = dur) -> float:
            return seg_start + x * seg_dur

        if kind == "pause":
            left = i > 0 and kinds[i - 1] != "pause"
            right = i + 1 < len(segs) and kinds[i + 1] != "pause"
            if snapped:
                k0 = math.ceil(seg.start * fps - _EPS)
                k1 = min(math.ceil(seg.end * fps - _EPS) - 1, last)
                m = pl.margin_frames(fps)
                k0, k1 = k0 + (m if left else 0), k1 - (m if right else 0)
                if k1 < k0:
                    k = _frame_of(pos(0.5), fps, pl.snap, last)
                    k0 = k1 = k
                where = frame_span(k0, k1)
            else:
                m = pl.margin_seconds(fps)
                where = span(seg.start + (m if left else 0.0), seg.end - (m if right else 0.0),
                             pos(0.5))
            targets.append(Target(viseme=vmap.pauses[ph], phone=ph, segment=i, role="pause",
                                  **where))
        elif kind == "vowel":
            rule = vmap.vowels[ph]
            if rule.long:
                centre = pos(pl.vowel)
                align = pl.long_vowel_hold_align
                if snapped:
                    h = pl.hold_frames(fps)
                    k = _frame_of(centre, fps, pl.snap, last)
                    k0 = {"end": k - h, "start": k, "centre": k - h // 2}[align]
                    where = frame_span(k0, k0 + h)
                else:
                    h = min(pl.hold_seconds(fps), dur)
                    t0 = {"end": centre - h, "start": centre, "centre": centre - h / 2}[align]
                    t0 = min(max(t0, seg.start), seg.end - h)
                    where = span(t0, t0 + h)
                targets.append(Target(viseme=rule.viseme, phone=ph, segment=i,
                                      role="long-vowel", **where))
            else:
                t, fr = point(pos(pl.vowel))
                targets.append(Target(time=t, viseme=rule.viseme, phone=ph, segment=i,
                                      role="vowel", frames=fr))
        elif kind == "diphthong":
            for part, x in zip(vmap.diphthongs[ph], pl.diphthong, strict=True):
                t, fr = point(pos(x))
                targets.append(Target(time=t, viseme=vmap.vowels[part].viseme, phone=ph,
                                      segment=i, role="diphthong", part=part, frames=fr))
        else:
            rule = vmap.consonants[ph]
            if rule.shape == "context":
                continue
            ctxs = _contexts(i, (before[i], after[i]), segs, vmap)
            if rule.hold is not None:
                spans = list(rule.hold)
                if len(rule.parts) == 1 and len(ctxs) == 2:
                    # two contexts: the first half of the hold in the preceding vowel's
                    # context, the second in the following one's
                    (h0, h1), = spans
                    spans = [(h0, 0.5 * (h0 + h1)), (0.5 * (h0 + h1), h1)]
                parts = rule.parts * len(spans) if len(rule.parts) == 1 else rule.parts
                cs = ctxs * (len(spans) // len(ctxs))
                for part, c, (h0, h1) in zip(parts, cs, spans, strict=True):
                    where = held(pos(h0), pos(h1))
                    targets.append(Target(viseme=c + part + c, phone=ph, segment=i,
                                          role="consonant", part=part, context=c, **where))
                continue
            if len(rule.parts) == 1:
                xs = pl.consonant_both if len(ctxs) == 2 else (pl.consonant,)
                plan = [(rule.parts[0], c, x) for c, x in zip(ctxs, xs, strict=True)]
            else:
                cs = ctxs if len(ctxs) == 2 else ctxs * 2
                plan = list(zip(rule.parts, cs, pl.affricate, strict=True))
            for part, c, x in plan:
                t, fr = point(pos(x))
                targets.append(Target(time=t, viseme=c + part + c, phone=ph, segment=i,
                                      role="consonant", part=part, context=c, frames=fr))
    if not targets:
        t, fr = point(0.5 * utt.duration)
        targets.append(Target(time=t, viseme=next(iter(vmap.pauses.values()), REST),
                              phone=REST, segment=-1, role="rest", frames=fr))
    return targets


def attach_alpha(targets: Sequence[Target], model: ArticulatoryModel) -> list[Target]:
    """Return the targets with ``alpha`` set to their viseme's parameters in ``model``.

    Raises
    ------
    ModelError
        If the model has no viseme of a target's label.
    """
    cache_: dict[str, np.ndarray] = {}
    out = []
    for t in targets:
        if t.viseme not in cache_:
            try:
                a = np.asarray(model.alpha_of(t.viseme), dtype=float)
            except ModelError as exc:
                raise ModelError(f"the model has no viseme {t.viseme!r} (for phone "
                                 f"{t.phone!r}): {exc.message}") from None
            a.setflags(write=False)
            cache_[t.viseme] = a
        out.append(replace(t, alpha=cache_[t.viseme]))
    return out


def select_targets(utt: Utterance, vmap: str | Path | VisemeMap = "default", fps: float = 25.0,
                   model: ArticulatoryModel | None = None) -> list[Target]:
    """Place the key frames of ``utt`` and attach each target's ``alpha`` from ``model``.

    Parameters
    ----------
    utt
        A canonicalized utterance.
    vmap
        Viseme map (name, path or loaded map).
    fps
        Video frame rate in frames/s.
    model
        The articulatory model giving each corpus viseme's parameters; ``None`` for
        the bundled generic head.

    Returns
    -------
    list of Target
        With ``alpha`` set, in time order.
    """
    if model is None:
        from .model import load_model

        model = load_model()
    return attach_alpha(place_targets(utt, vmap, fps), model)


def target_matrix(targets: Sequence[Target]) -> np.ndarray:
    """Stack the targets' alpha into a ``(K, 6)`` array (``ValueError`` if one is missing)."""
    if any(t.alpha is None for t in targets):
        raise ValueError("targets have no alpha; use select_targets() or attach_alpha()")
    return np.array([t.alpha for t in targets], dtype=float).reshape(len(targets), -1)
