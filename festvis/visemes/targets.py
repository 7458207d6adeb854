"""Targets: the key frames (or held spans) of an articulation, and their parameters.

A :class:`Target` says which corpus viseme is reached when; :func:`attach_alpha` gives
each its articulatory parameters (``alpha``) from a model; :func:`target_matrix` stacks
them for the coarticulation models. Times are in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ModelError

if TYPE_CHECKING:  # pragma: no cover
    from ..model import ArticulatoryModel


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


def target_matrix(targets: Sequence[Target]) -> np.ndarray:
    """Stack the targets' alpha into a ``(K, 6)`` array (``ValueError`` if one is missing)."""
    if any(t.alpha is None for t in targets):
        raise ValueError("targets have no alpha; use select_targets() or attach_alpha()")
    return np.array([t.alpha for t in targets], dtype=float).reshape(len(targets), -1)
