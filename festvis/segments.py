"""The data model every reader returns: an utterance as timed phone segments.

Times are in seconds throughout. A :class:`Segment` keeps the phone label as it
stood in the source (``label``) and, once a phone set has been applied
(:func:`festvis.phonesets.canonicalize`), its canonical German SAMPA symbol
(``phone``). Pauses are canonical ``"_"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

PAUSE = "_"


#: Number of an utterance's first segment wherever festvis prints or writes one
#: (``segments``, ``keyframes``' ``segment`` column, ``compare``'s events): 1, as Praat
#: numbers the intervals of a tier, so "segment 5" is Praat's interval 5. Video frames
#: are counted from 0 instead (frame k shows time k/fps, as ffmpeg numbers frames and
#: as ``frame_00000.png`` is named); ``keyframes --first-frame 1`` gives the paper's.
FIRST_SEGMENT = 1


@dataclass(frozen=True)
class Segment:
    """One phone with its time span.

    Attributes
    ----------
    label
        The phone symbol exactly as the source wrote it (``"u:"``, ``"<p:>"``, ``"AH0"``).
    start, end
        Start and end time in seconds, ``start <= end``.
    phone
        Canonical German SAMPA, or ``None`` before a phone set has been applied.
    pitch
        MBROLA-style pitch targets: ``(position in % of the segment, f0 in Hz)`` pairs.
    line
        1-based line of the source file the segment came from, if known.
    """

    label: str
    start: float
    end: float
    phone: str | None = None
    pitch: tuple[tuple[float, float], ...] = ()
    line: int | None = None

    @property
    def duration(self) -> float:
        """Length of the segment in seconds."""
        return self.end - self.start

    @property
    def is_pause(self) -> bool:
        """True for a (canonical) pause."""
        return self.phone == PAUSE


@dataclass(frozen=True)
class Word:
    """A word with its time span in seconds (from TextGrid word tiers or Festival)."""

    text: str
    start: float
    end: float


@dataclass
class Utterance:
    """A phone segmentation with what is known about where it came from.

    Attributes
    ----------
    segments
        Contiguous, time-ordered segments (readers insert explicit pauses for gaps).
    phoneset
        Name of the phone set of the labels (a file in ``lexicon/``), or ``None`` if
        not yet known.
    source
        The file it was read from (``"-"`` for standard input).
    format
        The reader that produced it (``"pho"``, ``"textgrid"``, ``"festival-segs"``, ...).
    words
        Word spans, where the source has them.
    audio
        A sound file that belongs to the segmentation, where known.
    notes
        Things the reader or a later step wants the user to know (zero-length phones,
        gaps filled with pauses, phones mapped by their features ...).
    tier
        The tier the segments were read from (TextGrids), for messages.
    transcription
        ``True`` when each label is a sequence of phones written together (a
        canonical transcription such as WebMAUS's ``KAN`` tier): the phone set splits
        each label into its phones and divides the label's time evenly among them.
    phone_tiers
        Other tiers of the source that hold phones (TextGrids), named in the error
        when the labels read turn out to be words.
    """

    segments: list[Segment]
    phoneset: str | None = None
    source: str | None = None
    format: str | None = None
    words: list[Word] = field(default_factory=list)
    audio: Path | None = None
    notes: list[str] = field(default_factory=list)
    tier: str | None = None
    transcription: bool = False
    phone_tiers: tuple[str, ...] = ()

    @property
    def start(self) -> float:
        """Start time of the first segment in seconds (0 for an empty utterance)."""
        return self.segments[0].start if self.segments else 0.0

    @property
    def end(self) -> float:
        """End time of the last segment in seconds (0 for an empty utterance)."""
        return self.segments[-1].end if self.segments else 0.0

    @property
    def duration(self) -> float:
        """End of the last segment in seconds; an utterance's time axis starts at 0."""
        return self.end

    def labels(self) -> list[str]:
        """The source labels, in order."""
        return [s.label for s in self.segments]

    def phones(self) -> list[str | None]:
        """The canonical phones, in order (``None`` where not yet mapped)."""
        return [s.phone for s in self.segments]

    def with_segments(self, segments: Sequence[Segment], **changes: object) -> Utterance:
        """Return a copy with other segments (and optionally other fields)."""
        return replace(self, segments=list(segments), **changes)
