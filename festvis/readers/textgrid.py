"""Praat TextGrids (long and short text formats, UTF-8 or UTF-16) through praatio.

The phone tier is the one named by ``tier`` (a name, or a number counted from 1
as in Praat's object list and ``Get tier name...``), or else the first tier whose
name is a known phone-tier name (WebMAUS ``MAU``, MFA ``phones`` and ``Speaker - phones``,
``phone``, ``segments``, SPPAS ``PhonAlign``, ...). Empty intervals are pauses
(the phone set maps them to ``_``); WebMAUS's ``<p:>``, ``<nib>``, ``<usb>`` and
SPPAS's ``#`` are left to the phone set. Word spans come from a word tier
(``ORT``, ``words``, ``Speaker - words``, ``TokensAlign``).

Transcription tiers (:data:`TRANSCRIPTION_TIERS`: WebMAUS's ``KAN``, the
canonical pronunciation of each word in SAMPA, written without spaces) hold one
label per word that is a sequence of phones (``mItvOx``). Chosen with ``--tier``,
such a tier is read as a transcription: the phone set splits each label into its
phones and shares the word's time evenly among them (KAN has no phone times; the
aligned ``MAU`` tier has). A tier of words chosen by ``--tier`` (``ORT``) is
refused, naming the tier that holds the phones.

praatio does the parsing; festvis's Praat tokenizer
(:mod:`festvis.readers.praat_text`) supplies line numbers, catches negative
times (which praatio reads without their sign) and reads files praatio cannot
parse but Praat accepts.
"""

from __future__ import annotations

from ..errors import InputError
from ..segments import Utterance, Word
from . import praat_text
from ._text import Text
from .validate import RawSegment, build_utterance

NAME = "textgrid"

#: Names of phone tiers, most specific first (compared case-insensitively).
PHONE_TIERS = ("MAU", "phones", "phone", "phonemes", "phoneme", "segments", "segment",
               "PhonAlign", "phon", "phonetic", "sampa", "ipa")
#: Names of word tiers (compared case-insensitively).
WORD_TIERS = ("ORT", "words", "word", "TokensAlign", "tokens", "orthography")
#: Names of transcription tiers: one label per word, the word's phones written together
#: (compared case-insensitively). WebMAUS writes KAN in SAMPA.
TRANSCRIPTION_TIERS = ("KAN",)
#: The phone set a transcription tier is written in, unless ``--phoneset`` says otherwise.
TRANSCRIPTION_PHONESET = "webmaus_sampa"


def _is_named(name: str, wanted: tuple[str, ...]) -> str | None:
    low = name.strip().casefold()
    for w in wanted:
        wl = w.casefold()
        if low == wl or low.endswith(" - " + wl) or low.endswith("-" + wl):
            return w
    return None


def _read_tiers(text: Text) -> tuple[list[praat_text.Tier], list[str]]:
    """Tiers via praatio, with lines from the tokenizer; the tokenizer alone on failure."""
    from praatio.utilities import textgrid_io

    notes: list[str] = []
    src = text.source
    try:
        own = praat_text.parse_textgrid(text.text, src)
        own_error: InputError | None = None
    except InputError as exc:
        own, own_error = [], exc
    try:
        tg = textgrid_io.parseTextgridStr(text.text, includeEmptyIntervals=True)
        tiers = []
        for k, t in enumerate(tg["tiers"]):
            mine = own[k] if k < len(own) else None
            entries = []
            for i, e in enumerate(t["entries"]):
                line = mine.entries[i].line if mine and i < len(mine.entries) else 0
                if t["class"] == "IntervalTier":
                    entries.append(praat_text.Entry(float(e[0]), float(e[1]), str(e[2]), line))
                else:
                    entries.append(praat_text.Entry(float(e[0]), None, str(e[1]), line))
            tiers.append(praat_text.Tier(t["class"], str(t["name"]), float(t["xmin"]),
                                         float(t["xmax"]), tuple(entries),
                                         mine.line if mine else 0))
    except Exception as exc:  # praatio raises many kinds on malformed input
        if own_error is not None:
            raise InputError(f"malformed TextGrid: {own_error.message} (praatio: "
                             f"{type(exc).__name__}: {str(exc)[:80]})", file=src,
                             line=own_error.line) from None
        notes.append(f"praatio could not parse this TextGrid ({type(exc).__name__}); "
                     f"read with festvis's Praat text reader")
        return own, notes
    if own_error is not None:
        # praatio reads some broken files without complaint (a truncated tier, a wrong
        # count); Praat would refuse them, and so does festvis.
        raise InputError(f"malformed TextGrid: {own_error.message}", file=src,
                         line=own_error.line)
    if own:
        # praatio drops the sign of negative times; trust the tokenizer's numbers there.
        for t in own:
            for e in t.entries:
                if e.start < 0 or (e.end is not None and e.end < 0):
                    raise InputError(f"negative time in tier {t.name!r}", file=src,
                                     line=e.line)
        if [len(t.entries) for t in own] != [len(t.entries) for t in tiers]:
            notes.append("praatio and festvis's Praat reader disagree on this TextGrid; "
                         "festvis's reading (as Praat's) is used")
            return own, notes
    return tiers, notes


def choose_tier(tiers: list[praat_text.Tier], tier: str | None, src: str) -> praat_text.Tier:
    """Pick the phone tier (by name or number, else automatically); InputError if none.

    ``tier`` is a tier's name (exact, else ignoring case), or its number counted
    from 1 as Praat counts tiers (a name made only of digits wins over the number).
    A tier of words (``ORT``, ``words``) is refused, naming the phone tiers.
    """
    intervals = [t for t in tiers if t.tier_class == "IntervalTier"]
    listing = ", ".join(f"{k}: {t.name!r} ({len(t.entries)} interval"
                        f"{'' if len(t.entries) == 1 else 's'})"
                        for k, t in enumerate(tiers, 1) if t.tier_class == "IntervalTier"
                        ) or "none"
    if tier is not None:
        found = _find_tier(tiers, tier)
        if found is None:
            raise InputError(f"no tier named {tier!r}; interval tiers (number: name): "
                             f"{listing}", file=src)
        if found.tier_class != "IntervalTier":
            raise InputError(f"tier {found.name!r} is a point tier, not an interval tier",
                             file=src, line=found.line or None)
        if _is_named(found.name, WORD_TIERS):
            phones = phone_tiers(tiers, found)
            hint = (f"the phones are in tier {phones[0]!r}: use --tier {phones[0]}" if phones
                    else f"interval tiers: {listing}")
            raise InputError(f"tier {found.name!r} holds words, not phones; {hint}",
                             file=src, line=found.line or None)
        return found
    for wanted in PHONE_TIERS:
        for t in intervals:
            if _is_named(t.name, (wanted,)):
                return t
    if len(intervals) == 1 and _looks_like_phones(intervals[0]):
        return intervals[0]
    raise InputError(f"no phone tier found (looked for {', '.join(PHONE_TIERS[:8])}...); "
                     f"interval tiers (number: name): {listing}; choose one with --tier "
                     f"NAME or --tier NUMBER", file=src)


def _find_tier(tiers: list[praat_text.Tier], tier: str) -> praat_text.Tier | None:
    for match in (lambda t: t.name == tier, lambda t: t.name.casefold() == tier.casefold()):
        found = [t for t in tiers if match(t)]
        if found:
            return found[0]
    if tier.strip().isdigit():
        k = int(tier)
        if 1 <= k <= len(tiers):
            return tiers[k - 1]
        raise InputError(f"tier number {k} does not exist: the TextGrid has {len(tiers)} "
                         f"tier{'' if len(tiers) == 1 else 's'} (numbered from 1, as in Praat)")
    return None


def phone_tiers(tiers: list[praat_text.Tier], chosen: praat_text.Tier) -> list[str]:
    """Names of the interval tiers other than ``chosen`` that are named as phone tiers."""
    return [t.name for t in tiers if t is not chosen and t.tier_class == "IntervalTier"
            and _is_named(t.name, PHONE_TIERS)]


def _looks_like_phones(t: praat_text.Tier) -> bool:
    labels = [e.text.strip() for e in t.entries if e.text.strip()]
    return bool(labels) and all(len(lab) <= 4 and " " not in lab for lab in labels)


def parse(text: Text, *, tier: str | None = None) -> Utterance:
    """Read a Praat TextGrid's phone tier.

    Parameters
    ----------
    text
        The decoded file.
    tier
        Name or number (from 1) of the phone tier; ``None`` chooses it by name. A
        transcription tier (``KAN``) gives an utterance marked ``transcription``.

    Raises
    ------
    InputError
        For a malformed TextGrid, a missing tier, or invalid times.
    """
    src = text.source
    tiers, notes = _read_tiers(text)
    if not tiers:
        raise InputError("the TextGrid has no tiers", file=src)
    try:
        chosen = choose_tier(tiers, tier, src)
    except InputError as exc:
        if exc.file is None:
            raise InputError(exc.message, file=src) from None
        raise
    others = phone_tiers(tiers, chosen)
    transcription = _is_named(chosen.name, TRANSCRIPTION_TIERS) is not None
    if transcription:
        notes.append(f"tier {chosen.name!r} is a canonical transcription (one label per word): "
                     f"each label is split into its phones, sharing the word's time evenly"
                     + (f"; tier {others[0]!r} has the aligned phone times" if others else ""))
    if tier is None:
        notes.append(f"phone tier: {chosen.name!r}"
                     + (f" (other phone tiers: {', '.join(map(repr, others))})" if others
                        else ""))
    raw = [RawSegment(e.text, e.start, e.end if e.end is not None else e.start,
                      e.line or None) for e in chosen.entries]
    words: list[Word] = []
    for t in tiers:
        if t is not chosen and t.tier_class == "IntervalTier" and _is_named(t.name, WORD_TIERS):
            words = [Word(e.text.strip(), e.start, e.end or e.start) for e in t.entries
                     if e.text.strip()]
            break
    utt = build_utterance(raw, source=src, fmt=NAME, words=words, notes=notes,
                          phoneset=TRANSCRIPTION_PHONESET if transcription else None)
    utt.tier = chosen.name
    utt.transcription = transcription
    utt.phone_tiers = tuple(others)
    return utt
