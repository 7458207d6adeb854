"""Viseme maps: which corpus viseme each canonical phone calls for, and where key frames go.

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

This module reads and checks maps (:func:`load_viseme_map`); placing the targets is
:mod:`festvis.visemes.placement`.

Examples
--------
>>> vmap = load_viseme_map("paper")
>>> vmap.kind("a:"), vmap.kind("t"), vmap.kind("_")
('vowel', 'consonant', 'pause')
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from itertools import pairwise
from pathlib import Path
from typing import Any

from ..errors import InputError, UsageError
from ..fileio import read_toml
from ..options import rounding_lead_problem
from ..resources import available, data_dir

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
    rounding_lead_ms
        How far ahead of a rounded vowel's onset its lip rounding may show, in ms
        (``inf``: as far as the coarticulation model carries it; ``None``: the German
        default, :data:`festvis.coarticulation.rounding.GERMAN_ROUNDING_LEAD_S`).
        The context class says *which* vowel's shape a consonant anticipates; this
        says how early a rounded vowel's rounding is let through to the curves.
    """

    policy: str = "following"
    reach: int = -1
    fallback: str = "preceding"
    isolated: str = "a"
    rounding_lead_ms: float | None = None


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

    def with_rounding_lead(self, ms: float | None) -> VisemeMap:
        """The same map with ``context.rounding_lead_ms = ms`` (``--rounding-lead``)."""
        return replace(self, context=replace(self.context, rounding_lead_ms=ms))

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
    known = {f for f in ContextPolicy.__dataclass_fields__}
    for key in raw:
        if key not in known:
            raise InputError(f"unknown context setting {key!r}; expected one of "
                             + ", ".join(sorted(known)), file=where)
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
    lead = raw.get("rounding_lead_ms")
    if lead is not None:
        lead, problem = rounding_lead_problem(lead)
        if problem is not None:
            raise InputError(f"context.rounding_lead_ms: {problem}", file=where)
    return ContextPolicy(policy=policy, reach=reach, fallback=fallback, isolated=isolated,
                         rounding_lead_ms=lead)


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
