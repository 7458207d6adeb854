"""Key-frame placement: from the phones of an utterance, in context, to timed targets.

:func:`place_targets` is pure (segments in, targets out, no model): it finds each
phone's rule in the viseme map, the context class of each consonant from its
neighbouring vowels, and places the key frames of each phone class on a
:class:`FrameGrid` (exact times, or snapped to video frames when the map says so).
:func:`select_targets` also attaches each target's parameters from a model.

Times are in seconds. Frame ``k`` shows time ``k / fps`` (0-based; see
:mod:`festvis.frames`); the paper counts frames from 1.

Examples
--------
>>> from festvis.segments import Segment, Utterance
>>> utt = Utterance([Segment("a:", 0.0, 0.2, phone="a:"), Segment("t", 0.2, 0.3, phone="t"),
...                  Segment("a", 0.3, 0.5, phone="a")])
>>> [(t.viseme, round(t.time, 3)) for t in place_targets(utt, "paper", 25.0)]
[('a:', 0.04), ('ata', 0.2), ('ata', 0.24), ('a', 0.4)]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError, UnknownPhoneError
from ..frames import FRAME_EPS, check_fps, frame_of, n_frames
from ..segments import Segment, Utterance
from .map import REST, Placement, VisemeMap, load_viseme_map
from .targets import Target, attach_alpha

if TYPE_CHECKING:  # pragma: no cover
    from ..model import ArticulatoryModel

_Where = dict[str, Any]  # Target fields saying when: time, end, knots, frames


# ---------------------------------------------------------------------------
# the frame grid: where a time or a span lands
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FrameGrid:
    """The video frames of an utterance, and how key times land on them.

    Attributes
    ----------
    fps
        Frame rate in frames/s.
    last
        Index of the last frame (``n_frames - 1``).
    snap
        The map's snapping: ``"none"`` (exact times), ``"floor"`` or ``"round"``.
    """

    fps: float
    last: int
    snap: str

    @classmethod
    def of(cls, duration: float, fps: float, snap: str) -> FrameGrid:
        """The grid of an utterance of ``duration`` seconds."""
        return cls(fps=fps, last=n_frames(duration, fps) - 1, snap=snap)

    @property
    def snapped(self) -> bool:
        """True when key frames are snapped to video frames."""
        return self.snap != "none"

    def frame(self, t: float) -> int:
        """The frame a key time ``t`` (s) snaps to."""
        return frame_of(t, self.fps, self.snap, self.last)

    def point(self, t: float) -> tuple[float, tuple[int, int] | None]:
        """A key frame at ``t`` (s): its time, and its frame when snapped."""
        if not self.snapped:
            return t, None
        k = self.frame(t)
        return k / self.fps, (k, k)

    def span(self, t0: float, t1: float, centre: float | None = None) -> _Where:
        """A hold from t0 to t1 (seconds; exact times); ``centre`` if it is empty."""
        if t1 <= t0:
            t, fr = self.point(0.5 * (t0 + t1) if centre is None else centre)
            return {"time": t, "end": t, "frames": fr}
        n = max(2, math.ceil((t1 - t0) * self.fps - FRAME_EPS) + 1)
        knots = tuple(float(x) for x in np.linspace(t0, t1, n))
        return {"time": t0, "end": t1, "knots": knots}

    def frame_span(self, k0: int, k1: int) -> _Where:
        """A hold over frames k0..k1 (clipped to the video; one frame if empty)."""
        k0, k1 = max(0, k0), min(self.last, k1)
        if k1 < k0:
            k0 = k1 = min(max(k0, 0), self.last)
        return {"time": k0 / self.fps, "end": k1 / self.fps,
                "knots": tuple(k / self.fps for k in range(k0, k1 + 1)), "frames": (k0, k1)}

    def held(self, t0: float, t1: float) -> _Where:
        """A consonant hold from t0 to t1 (s): exact, or the frames within it if snapped.

        The knots of an exact hold are its ends and every video frame between them,
        so that interpolating models (spline, pchip, linear) pass through the
        target at each frame of the hold, not only at evenly spaced knots that
        a spline may bend away from between them.
        """
        fps = self.fps
        if not self.snapped:
            if t1 <= t0:
                return self.span(t0, t1)
            k = np.arange(math.floor(t0 * fps) + 1, math.ceil(t1 * fps)) / fps
            inner = [float(x) for x in k if t0 + 1e-4 < x < t1 - 1e-4]
            return {"time": t0, "end": t1, "knots": (t0, *inner, t1)}
        k0 = math.ceil(t0 * fps - FRAME_EPS)
        k1 = min(math.floor(t1 * fps + FRAME_EPS), self.last)
        if k1 < k0:  # no frame inside: the frame nearest the centre
            k0 = k1 = self.frame(0.5 * (t0 + t1))
        return self.frame_span(k0, k1)


# ---------------------------------------------------------------------------
# context: the neighbouring vowels of each consonant
# ---------------------------------------------------------------------------


@dataclass
class _Vowel:
    index: int
    anticipatory: str  # class for a consonant before it
    carryover: str  # class for a consonant after it


_Neighbour = tuple[_Vowel | None, int]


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


def _vowel_info(phones: list[str], kinds: list[str], vmap: VisemeMap) -> dict[int, _Vowel]:
    """The context classes each vowel (and diphthong) gives its neighbouring consonants."""
    info: dict[int, _Vowel] = {}
    for i, (ph, kind) in enumerate(zip(phones, kinds, strict=True)):
        if kind == "vowel":
            r = vmap.vowels[ph]
            info[i] = _Vowel(i, r.anticipatory_class, r.carryover_class)
        elif kind == "diphthong":
            on, off = (vmap.vowels[p] for p in vmap.diphthongs[ph])
            info[i] = _Vowel(i, on.anticipatory_class, off.carryover_class)
    return info


def _neighbour_vowels(kinds: list[str], phones: list[str], vowel_info: dict[int, _Vowel],
                      vmap: VisemeMap, step: int) -> list[_Neighbour]:
    """For every segment: the nearest vowel in direction ``step`` before a pause, and how
    many corpus consonants lie between (the glottal stop is transparent). One pass."""
    n = len(kinds)
    out: list[_Neighbour] = [(None, 0)] * n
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


def _nearer(seg: Segment, segs: Sequence[Segment], prev: _Vowel | None, nxt: _Vowel | None,
            use: tuple[bool, bool]) -> str | None:
    """The class of the nearer of the vowels in use (preceding, following), if any."""
    p_cls = prev.carryover if prev is not None else None
    n_cls = nxt.anticipatory if nxt is not None else None
    p_on, n_on = use
    if p_on and n_on:
        centre = 0.5 * (seg.start + seg.end)
        d_prev = centre - segs[prev.index].end  # type: ignore[union-attr]
        d_next = segs[nxt.index].start - centre  # type: ignore[union-attr]
        return p_cls if d_prev < d_next else n_cls
    return p_cls if p_on else (n_cls if n_on else None)


def _contexts(i: int, prev_next: tuple[_Neighbour, _Neighbour], segs: Sequence[Segment],
              vmap: VisemeMap) -> list[str]:
    """The context class(es) of consonant ``i``: one, or two (preceding, following)."""
    ctx = vmap.context
    (prev, n_prev), (nxt, n_next) = prev_next
    p_ok = prev is not None and (ctx.reach < 0 or n_prev <= ctx.reach)
    n_ok = nxt is not None and (ctx.reach < 0 or n_next <= ctx.reach)
    p_cls = prev.carryover if prev is not None else None
    n_cls = nxt.anticipatory if nxt is not None else None
    chosen: list[str | None]
    if ctx.policy == "both":
        chosen = [c for c, ok in ((p_cls, p_ok), (n_cls, n_ok)) if ok]
    elif ctx.policy == "following":
        chosen = [n_cls if n_ok else (p_cls if p_ok else None)]
    elif ctx.policy == "preceding":
        chosen = [p_cls if p_ok else (n_cls if n_ok else None)]
    else:
        chosen = [_nearer(segs[i], segs, prev, nxt, (p_ok, n_ok))]
    found = [c for c in chosen if c is not None]
    if found:
        return found
    has_p, has_n = prev is not None, nxt is not None
    if ctx.fallback == "following":
        fb = n_cls if has_n else p_cls
    elif ctx.fallback == "preceding":
        fb = p_cls if has_p else n_cls
    else:
        fb = _nearer(segs[i], segs, prev, nxt, (has_p, has_n))
    return [fb if fb is not None else ctx.isolated]


# ---------------------------------------------------------------------------
# one function per phone class
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Phone:
    """One segment to place: its index, canonical phone and time span (s)."""

    index: int
    phone: str
    seg: Segment

    def at(self, x: float) -> float:
        """The time (s) at fraction ``x`` of the segment (0 onset, 1 offset)."""
        return self.seg.start + x * (self.seg.end - self.seg.start)


def _pause_targets(p: _Phone, kinds: list[str], grid: FrameGrid, vmap: VisemeMap) -> list[Target]:
    """The rest position over a pause, kept a margin away from edges next to speech."""
    i, seg, pl, fps = p.index, p.seg, vmap.placement, grid.fps
    left = i > 0 and kinds[i - 1] != "pause"
    right = i + 1 < len(kinds) and kinds[i + 1] != "pause"
    if grid.snapped:
        k0 = math.ceil(seg.start * fps - FRAME_EPS)
        k1 = min(math.ceil(seg.end * fps - FRAME_EPS) - 1, grid.last)
        m = pl.margin_frames(fps)
        k0, k1 = k0 + (m if left else 0), k1 - (m if right else 0)
        if k1 < k0:
            k0 = k1 = grid.frame(p.at(0.5))
        where = grid.frame_span(k0, k1)
    else:
        m = pl.margin_seconds(fps)
        where = grid.span(seg.start + (m if left else 0.0), seg.end - (m if right else 0.0),
                          p.at(0.5))
    return [Target(viseme=vmap.pauses[p.phone], phone=p.phone, segment=i, role="pause",
                   **where)]


def _long_vowel_where(p: _Phone, grid: FrameGrid, pl: Placement, not_before: float) -> _Where:
    """The hold of a long vowel around its key position, aligned as the map says.

    A snapped hold that ends at a very short vowel's key frame would reach back
    over the key frame of the target before it; it starts at that key frame
    instead (``not_before``, s), so the targets stay in time order.
    """
    centre = p.at(pl.vowel)
    align = pl.long_vowel_hold_align
    if grid.snapped:
        h = pl.hold_frames(grid.fps)
        k = grid.frame(centre)
        k0 = {"end": k - h, "start": k, "centre": k - h // 2}[align]
        k0 = max(k0, round(not_before * grid.fps))
        return grid.frame_span(k0, k0 + h)
    seg = p.seg
    h = min(pl.hold_seconds(grid.fps), seg.end - seg.start)
    t0 = {"end": centre - h, "start": centre, "centre": centre - h / 2}[align]
    t0 = min(max(t0, seg.start), seg.end - h)
    return grid.span(t0, t0 + h)


def _vowel_targets(p: _Phone, grid: FrameGrid, vmap: VisemeMap,
                   not_before: float) -> list[Target]:
    """A vowel's sustained viseme: a key frame, or a short hold for a long vowel.

    ``not_before`` (s) is the time of the target before it; a hold never starts earlier.
    """
    rule = vmap.vowels[p.phone]
    if rule.long:
        return [Target(viseme=rule.viseme, phone=p.phone, segment=p.index, role="long-vowel",
                       **_long_vowel_where(p, grid, vmap.placement, not_before))]
    t, fr = grid.point(p.at(vmap.placement.vowel))
    return [Target(time=t, viseme=rule.viseme, phone=p.phone, segment=p.index, role="vowel",
                   frames=fr)]


def _diphthong_targets(p: _Phone, grid: FrameGrid, vmap: VisemeMap) -> list[Target]:
    """A diphthong's onset and offset vowels, one key frame each."""
    out = []
    for part, x in zip(vmap.diphthongs[p.phone], vmap.placement.diphthong, strict=True):
        t, fr = grid.point(p.at(x))
        out.append(Target(time=t, viseme=vmap.vowels[part].viseme, phone=p.phone,
                          segment=p.index, role="diphthong", part=part, frames=fr))
    return out


def _held_consonant_targets(p: _Phone, ctxs: list[str], grid: FrameGrid,
                            vmap: VisemeMap) -> list[Target]:
    """A consonant held over its occlusion or constriction: one hold per part."""
    rule = vmap.consonants[p.phone]
    spans = list(rule.hold or ())
    if len(rule.parts) == 1 and len(ctxs) == 2:
        # two contexts: the first half of the hold in the preceding vowel's
        # context, the second in the following one's
        (h0, h1), = spans
        spans = [(h0, 0.5 * (h0 + h1)), (0.5 * (h0 + h1), h1)]
    parts = rule.parts * len(spans) if len(rule.parts) == 1 else rule.parts
    cs = ctxs * (len(spans) // len(ctxs))
    return [Target(viseme=c + part + c, phone=p.phone, segment=p.index, role="consonant",
                   part=part, context=c, **grid.held(p.at(h0), p.at(h1)))
            for part, c, (h0, h1) in zip(parts, cs, spans, strict=True)]


def _consonant_targets(p: _Phone, ctxs: list[str], grid: FrameGrid,
                       vmap: VisemeMap) -> list[Target]:
    """A consonant's VCV viseme(s) in its context class(es); none for a context shape."""
    rule, pl = vmap.consonants[p.phone], vmap.placement
    if rule.shape == "context":
        return []
    if rule.hold is not None:
        return _held_consonant_targets(p, ctxs, grid, vmap)
    if len(rule.parts) == 1:
        xs = pl.consonant_both if len(ctxs) == 2 else (pl.consonant,)
        plan = [(rule.parts[0], c, x) for c, x in zip(ctxs, xs, strict=True)]
    else:
        cs = ctxs if len(ctxs) == 2 else ctxs * 2
        plan = list(zip(rule.parts, cs, pl.affricate, strict=True))
    out = []
    for part, c, x in plan:
        t, fr = grid.point(p.at(x))
        out.append(Target(time=t, viseme=c + part + c, phone=p.phone, segment=p.index,
                          role="consonant", part=part, context=c, frames=fr))
    return out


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
    segs = utt.segments
    grid = FrameGrid.of(utt.duration, fps, vmap.placement.snap)
    phones, kinds = [], []
    for seg in segs:
        ph, kind = _segment_phone(utt, seg, vmap)
        phones.append(ph)
        kinds.append(kind)
    vowels = _vowel_info(phones, kinds, vmap)
    before = _neighbour_vowels(kinds, phones, vowels, vmap, -1)
    after = _neighbour_vowels(kinds, phones, vowels, vmap, +1)
    targets: list[Target] = []
    for i, seg in enumerate(segs):
        p = _Phone(i, phones[i], seg)
        if kinds[i] == "pause":
            targets += _pause_targets(p, kinds, grid, vmap)
        elif kinds[i] == "vowel":
            targets += _vowel_targets(p, grid, vmap, targets[-1].time if targets else 0.0)
        elif kinds[i] == "diphthong":
            targets += _diphthong_targets(p, grid, vmap)
        else:
            ctxs = _contexts(i, (before[i], after[i]), segs, vmap)
            targets += _consonant_targets(p, ctxs, grid, vmap)
    if not targets:
        t, fr = grid.point(0.5 * utt.duration)
        targets.append(Target(time=t, viseme=next(iter(vmap.pauses.values()), REST),
                              phone=REST, segment=-1, role="rest", frames=fr))
    return targets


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
        from ..model import load_model

        model = load_model()
    return attach_alpha(place_targets(utt, vmap, fps), model)
