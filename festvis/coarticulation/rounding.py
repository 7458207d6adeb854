"""German anticipatory rounding: how far ahead of a rounded vowel the lips may protrude.

How early the lips round for a rounded vowel differs between languages. For English
and Swedish, protrusion has been measured to start up to about 600 ms ahead, across
several consonants (Lubker 1981; Lubker & Gay 1982, "Anticipatory labial
coarticulation: experimental, biological, and linguistic variables", JASA 71:
437-448). German contrasts rounded and unrounded front vowels (Tür/Tier, Kuss/Kiss,
Hüte/Hiete), so the lips cannot announce a rounding long before the vowel without
blurring the contrast; for Standard Austrian German, Moosmüller found protrusion to
start only at the release of the consonant before the rounded vowel. That release
comes before the vowel's acoustic onset by the consonant's release phase (the
aspiration of a fortis stop, which segmentations give to the stop: German /p t k/
have voice onset times of the order of 50 ms, Jessen 1998, "Phonetics and phonology
of tense and lax obstruents in German"). festvis's default lead is therefore
:data:`GERMAN_ROUNDING_LEAD_S` = 50 ms: no rounding of a vowel shows more than 50 ms
before its onset, whatever the coarticulation model. It is a setting of the viseme
map, ``rounding_lead_ms`` in its ``[context]`` (50 in the shipped maps; no key: this
default; ``"off"``: the model's own anticipation), which ``--rounding-lead MS``
overrides for one run (:func:`lead_seconds` turns it into the ``lead`` below).

How (:func:`limit_rounding_lead`)
----------------------------------
For the rounded vowels of an utterance, in order, the trajectory is computed again
for the utterance in which that vowel and every later rounded vowel are replaced by
their unrounded counterparts (:data:`UNROUNDED`: u: -> i:, y: -> i:, U -> I, Y -> I,
o: -> e:, 2: -> e:, O -> E, 9 -> E), with the same times, viseme map and model: the
minimal-pair word. Before ``onset - lead`` of a rounded vowel, the curves are those
of that word; from then on, the model's own. The kinematic limits
(:mod:`festvis.coarticulation.kinematics`), applied afterwards, turn the switch
into a movement. The lead is measured on minimal pairs by :func:`rounding_lead`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from ..segments import Segment

#: The default lead in seconds (see the module docstring for the sources).
GERMAN_ROUNDING_LEAD_S = 0.050

#: Each rounded German vowel and its unrounded counterpart (same height and length).
UNROUNDED: dict[str, str] = {"u:": "i:", "y:": "i:", "U": "I", "Y": "I", "o:": "e:",
                             "2:": "e:", "O": "E", "9": "E", "OY": "aI"}


def lead_seconds(ms: float | None) -> float | None:
    """A viseme map's ``context.rounding_lead_ms`` as the ``lead`` of
    :func:`limit_rounding_lead` in seconds: ``None`` (not given) is the German
    default, ``inf`` (``"off"`` in the map) is ``None`` (no limit)."""
    if ms is None:
        return GERMAN_ROUNDING_LEAD_S
    return None if not np.isfinite(ms) else float(ms) / 1000.0


def rounded_vowels(segments: Sequence[Segment]) -> list[int]:
    """Indices of the segments whose phone is a rounded vowel with a counterpart."""
    return [i for i, s in enumerate(segments) if s.phone in UNROUNDED and s.end > s.start]


def unrounded(segments: Sequence[Segment], which: Sequence[int]) -> list[Segment]:
    """The segments with the rounded vowels at ``which`` replaced by their counterparts."""
    out = list(segments)
    for i in which:
        phone = UNROUNDED[out[i].phone]
        out[i] = replace(out[i], phone=phone, label=phone)
    return out


def limit_rounding_lead(alpha: np.ndarray, times: np.ndarray, segments: Sequence[Segment],
                        counterfactual: Callable[[list[Segment]], np.ndarray],
                        lead: float = GERMAN_ROUNDING_LEAD_S) -> np.ndarray:
    """Keep every rounded vowel's lip rounding from showing more than ``lead`` ahead.

    Parameters
    ----------
    alpha
        The model's trajectory (T, K) at ``times`` (s).
    segments
        The utterance's canonical segments.
    counterfactual
        ``(segments, window) -> alpha`` at the times ``times[window]`` (``window`` a
        boolean mask): the same model, map and head run on other segments (the
        minimal-pair word). Only the frames it replaces are asked for, so that the
        cost grows with the utterance, not with its square.
    lead
        Seconds; ``inf`` leaves the trajectory alone.

    Returns
    -------
    ndarray (T, K)
    """
    t = np.asarray(times, dtype=float)
    out = np.asarray(alpha, dtype=float).copy()
    if not np.isfinite(lead):
        return out
    vowels = rounded_vowels(segments)
    previous = -np.inf
    for j, i in enumerate(vowels):
        cut = segments[i].start - lead
        window = (t >= previous) & (t < cut)
        if window.any():
            out[window] = np.asarray(counterfactual(unrounded(segments, vowels[j:]), window),
                                     dtype=float)
        previous = max(previous, cut)
    return out


def rounding_lead(times: np.ndarray, rounded: np.ndarray, spread: np.ndarray,
                  vowel_start: float, fraction: float = 0.1) -> float:
    """The rounding lead (s) of a minimal pair: how long before the vowel's onset the
    rounded word's lips start to differ from the unrounded word's.

    Parameters
    ----------
    times
        Frame times (s), shared by both words (same segment times).
    rounded, spread
        Lip protrusion (mm) of the rounded and of the unrounded word.
    vowel_start
        Onset of the vowel (s).
    fraction
        The difference counts from ``fraction`` of its largest value within the
        vowel (10 %: the start of the movement, not the noise).

    Returns
    -------
    float
        ``vowel_start - t0`` where ``t0`` is the first time from which the
        difference stays above the threshold up to the vowel; negative when the
        rounding starts after the vowel's onset.
    """
    t = np.asarray(times, dtype=float)
    diff = np.asarray(rounded, dtype=float) - np.asarray(spread, dtype=float)
    inside = t >= vowel_start - 1e-9
    peak = diff[inside].max()
    if peak <= 0:
        return float("nan")
    level = fraction * peak
    first_peak = int(np.flatnonzero(inside & (diff >= peak - 1e-12))[0])
    k = first_peak
    while k > 0 and diff[k - 1] > level:
        k -= 1
    return float(vowel_start - t[k])


__all__ = ["GERMAN_ROUNDING_LEAD_S", "UNROUNDED", "limit_rounding_lead", "rounded_vowels",
           "rounding_lead", "unrounded"]
