"""Which segments of an utterance the comparison measures look at.

The measures of :mod:`festvis.compare.metrics` are about articulatory events
that phoneticians check first when they judge a coarticulation model: the lips
must close in a bilabial, the lower lip must reach the upper teeth in /f v/,
rounding must start before a rounded vowel, vowels must reach their targets and
the face must come to rest in pauses. This module turns phone segments into
such :class:`Event` spans, from the phones' articulatory features.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..segments import PAUSE, Segment

#: The event kinds, in the order reports list them.
KINDS = ("bilabial", "labiodental", "rounded_vowel", "vowel", "pause")


@dataclass(frozen=True)
class Event:
    """A segment that one of the comparison measures looks at.

    Attributes
    ----------
    kind
        One of :data:`KINDS`.
    index
        Index of the segment in the utterance.
    phone
        Its canonical German SAMPA symbol.
    start, end
        The segment's span in seconds.
    prev_mid, next_mid
        Midpoints of the neighbouring segments in seconds (the segment's own
        start/end at the utterance's edges): the window in which a gesture that
        belongs to this segment may start early or end late.
    """

    kind: str
    index: int
    phone: str
    start: float
    end: float
    prev_mid: float
    next_mid: float


def _parts(feat: Any, phone: str) -> list[str]:
    parts = tuple(getattr(feat, "parts", ()) or ())
    return list(parts) if parts else [phone]


def segment_kinds(phone: str, features: Callable[[str], Any]) -> list[str]:
    """Return the event kinds of one canonical phone (possibly several, possibly none).

    Parameters
    ----------
    phone
        Canonical German SAMPA (``"p"``, ``"pf"``, ``"u:"``, ``"OY"``, ``"_"``).
    features
        ``phone -> PhoneFeatures`` (normally :func:`festvis.phonesets.features`).

    Notes
    -----
    Affricates and diphthongs count by their parts: ``pf`` is both bilabial and
    labiodental; a diphthong is a rounded vowel when its first part is rounded
    (``OY`` but not ``aU``), since the rounding lead is measured at the vowel's onset.
    """
    if phone == PAUSE:
        return ["pause"]
    feat = features(phone)
    if feat.kind == "pause":
        return ["pause"]
    kinds: list[str] = []
    if feat.kind == "vowel":
        first = _parts(feat, phone)[0]
        first_feat = features(first) if first != phone else feat
        if bool(getattr(first_feat, "rounded", False)):
            kinds.append("rounded_vowel")
        kinds.append("vowel")
        return kinds
    places = []
    for part in _parts(feat, phone):
        part_feat = features(part) if part != phone else feat
        places.append(str(getattr(part_feat, "place", "") or ""))
    if "bilabial" in places:
        kinds.append("bilabial")
    if "labiodental" in places:
        kinds.append("labiodental")
    return kinds


def find_events(segments: Sequence[Segment], features: Callable[[str], Any]) -> list[Event]:
    """List the events of an utterance's canonical segments, in time order.

    Segments without a canonical phone (``phone is None``) are an error of the
    caller: canonicalize the utterance first.
    """
    events: list[Event] = []
    mids = [(s.start + s.end) / 2 for s in segments]
    for i, seg in enumerate(segments):
        if seg.phone is None:
            raise ValueError(f"segment {i} ({seg.label!r}) has no canonical phone")
        prev_mid = mids[i - 1] if i > 0 else seg.start
        next_mid = mids[i + 1] if i + 1 < len(segments) else seg.end
        for kind in segment_kinds(seg.phone, features):
            events.append(Event(kind, i, seg.phone, seg.start, seg.end, prev_mid, next_mid))
    return events
