"""Phone sets: every input alphabet mapped onto canonical German SAMPA.

A phone set is a TOML file in ``lexicon/`` (found through
:func:`festvis.resources.data_dir`). The canonical set ``sampa_de`` carries the
articulatory features of every canonical phone; every other set maps its symbols
onto canonical phones (``[phones]``), usually after inheriting a whole set
(``inherit``). English sets map each phone onto its nearest German phone.

Schema of a phone-set file (all keys but ``name`` optional)::

    name = "mbrola_de"                 # must equal the file name
    description = "one line"
    language = "de"
    priority = 90                      # tie-break of detection (higher wins)
    inherit = ["sampa_de"]             # start from these sets' mappings and pauses
    pause = ["_", "<p:>"]              # symbols that are pauses (canonical "_")
    nonspeech = ["<nib>", "spn"]       # noise labels: shown as pauses, listed in notes
    [normalize]                        # tried when a label is not found as written
    strip_suffixes = ["_loud"]         #   suffixes to remove ("a_loud" -> "a")
    split_prefixes = ["?"]             #   prefix read as its own phone ("?a" -> "? a")
    strip_chars = "ˈˌ"                 #   characters to delete (stress marks)
    strip_trailing_digits = true       #   ARPAbet stress ("AH0" -> "AH")
    case_insensitive = true            #   compare case-folded
    [phones]                           # symbol -> canonical phone(s)
    "EI" = "e:"
    "eA" = "e: 6"                      # spaces: a sequence; the segment is split
    [features."a:"]                    # sampa_de: the canonical phones' features;
    kind = "vowel"  ...                #   other sets: a phone without a [phones] entry
                                       #   maps to the nearest canonical phone by these

A segment whose label maps to a sequence is split: a leading glottal stop gets
``min(30 ms, duration / 3)``, the other parts share the rest equally.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import cache

from .errors import InputError, UnknownPhoneError, UsageError
from .segments import PAUSE, Segment, Utterance

CANONICAL = "sampa_de"
UNKNOWN_MODES = ("error", "warn")

#: Ordered feature scales (index distance is the feature distance).
HEIGHTS = ("close", "near-close", "close-mid", "mid", "open-mid", "near-open", "open")
BACKNESS = ("front", "near-front", "central", "near-back", "back")
PLACES = ("bilabial", "labiodental", "dental", "alveolar", "postalveolar", "retroflex",
          "palatal", "velar", "uvular", "pharyngeal", "glottal")
MANNERS = ("plosive", "affricate", "fricative", "nasal", "lateral", "approximant", "trill",
           "tap")
LIPS = ("closure", "labiodental", "protruded", "rounded", "none")
KINDS = ("vowel", "consonant", "pause")

#: Longest a glottal stop split off a vowel may last, in seconds.
GLOTTAL_SPLIT_MAX_S = 0.030


@dataclass(frozen=True)
class PhoneFeatures:
    """Articulatory features of one canonical phone.

    Attributes
    ----------
    kind
        ``"vowel"``, ``"consonant"`` or ``"pause"``.
    height, backness
        Vowels: tongue height and backness (see :data:`HEIGHTS`, :data:`BACKNESS`);
        for diphthongs those of the first part. ``None`` for consonants.
    rounded, long
        Vowels: lip rounding; phonological length (diphthongs are long).
    parts
        Diphthongs and affricates: the canonical phones they consist of.
    place, manner, voiced
        Consonants: place and manner of articulation, voicing.
    lips
        What the lips do: ``"closure"`` (p b m, pf), ``"labiodental"`` (f v),
        ``"protruded"`` (S Z tS), ``"rounded"`` (rounded vowels), ``"none"``.
    labial
        True when the lips take part (``lips != "none"``).
    """

    kind: str
    height: str | None = None
    backness: str | None = None
    rounded: bool = False
    long: bool = False
    parts: tuple[str, ...] = ()
    place: str | None = None
    manner: str | None = None
    voiced: bool = False
    lips: str = "none"
    labial: bool = False


@dataclass(frozen=True)
class PhoneSet:
    """A phone alphabet and its mapping onto canonical German SAMPA.

    Use :func:`load_phoneset` to get one; :meth:`lookup` maps a label.
    """

    name: str
    description: str = ""
    language: str = ""
    priority: int = 0
    mapping: dict[str, tuple[str, ...]] = field(default_factory=dict)
    pause: frozenset[str] = frozenset()
    nonspeech: frozenset[str] = frozenset()
    strip_suffixes: tuple[str, ...] = ()
    split_prefixes: tuple[str, ...] = ()
    strip_chars: str = ""
    strip_trailing_digits: bool = False
    case_insensitive: bool = False
    features: dict[str, PhoneFeatures] = field(default_factory=dict)

    @property
    def symbols(self) -> frozenset[str]:
        """Every symbol the set knows as written (phones, pauses, noise labels)."""
        return frozenset(self.mapping) | self.pause | self.nonspeech

    def _direct(self, label: str) -> tuple[str, ...] | None:
        if label in self.pause or label in self.nonspeech:
            return (PAUSE,)
        if label in self.mapping:
            return self.mapping[label]
        if self.case_insensitive:
            folded = _folded(self)
            return folded.get(label.casefold())
        return None

    def lookup(self, label: str) -> tuple[str, ...] | None:
        """Map a source label onto canonical phones.

        Parameters
        ----------
        label
            The phone as the source wrote it; surrounding white space is ignored
            and an empty label is a pause.

        Returns
        -------
        tuple of str or None
            One canonical phone, or several for a label that stands for a
            sequence (``"?aI"`` -> ``("?", "aI")``); ``None`` if unknown.
        """
        s = label.strip()
        if not s:
            return (PAUSE,)
        found = self._direct(s)
        if found is not None:
            return found
        norm = self.normalize(s)
        if norm != s and norm:
            found = self._direct(norm)
            if found is not None:
                return found
        for prefix in self.split_prefixes:
            if norm.startswith(prefix) and len(norm) > len(prefix):
                head = self._direct(prefix)
                rest = self.lookup(norm[len(prefix):])
                if head is not None and rest is not None and PAUSE not in rest:
                    return head + rest
        return None

    def normalize(self, label: str) -> str:
        """Apply the set's ``[normalize]`` rules (suffixes, stress marks, digits)."""
        s = label
        changed = True
        while changed:
            changed = False
            for suffix in self.strip_suffixes:
                if s.endswith(suffix) and len(s) > len(suffix):
                    s = s[: -len(suffix)]
                    changed = True
        if self.strip_chars:
            s = "".join(c for c in s if c not in self.strip_chars)
        if self.strip_trailing_digits:
            s = s.rstrip("0123456789") or s
        return s

    def is_nonspeech(self, label: str) -> bool:
        """True for a noise/non-speech label that is shown as a pause."""
        s = label.strip()
        return s in self.nonspeech or self.normalize(s) in self.nonspeech


@cache
def _folded(ps: PhoneSet) -> dict[str, tuple[str, ...]]:
    return {k.casefold(): v for k, v in ps.mapping.items()}


# PhoneSet holds dicts, so it is not hashable by value; hash by identity for the cache.
PhoneSet.__hash__ = object.__hash__  # type: ignore[method-assign]


# --------------------------------------------------------------------------- loading


def available_phonesets() -> list[str]:
    """Names of the phone sets shipped in ``lexicon/``.

    Every ``*.toml`` there is a phone set unless it has none of the phone-set keys
    (``phones``, ``features``, ``inherit``, ``pause``): other data may share the
    folder (a pronunciation lexicon, say) without being taken for a phone set.
    """
    from .resources import available

    return [n for n in available("lexicon") if _is_phoneset_file(n)]


@cache
def _is_phoneset_file(name: str) -> bool:
    from .resources import data_file

    try:
        data = tomllib.loads(data_file("lexicon", name).read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        return True  # a broken phone-set file must fail loudly in load_phoneset
    return any(key in data for key in ("phones", "features", "inherit", "pause"))


def load_phoneset(name: str) -> PhoneSet:
    """Load the phone set ``name`` from ``lexicon/<name>.toml`` (cached).

    Raises
    ------
    UsageError
        If there is no such phone set (the message lists the available ones).
    InputError
        If the file is malformed or maps onto a phone that is not canonical.
    """
    return _load(name, ())


@cache
def _load(name: str, chain: tuple[str, ...]) -> PhoneSet:
    from .resources import data_file

    if name in chain:
        raise InputError(f"phone set {name!r} inherits from itself ({' -> '.join(chain)})")
    path = data_file("lexicon", name)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"malformed phone-set file: {exc}", file=path) from None
    try:
        return _build(name, data, (*chain, name))
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise InputError(f"malformed phone-set file: {exc}", file=path) from None


def _build(name: str, data: dict, chain: tuple[str, ...]) -> PhoneSet:
    features = {sym: _features(sym, spec) for sym, spec in data.get("features", {}).items()}
    mapping: dict[str, tuple[str, ...]] = {}
    pause: set[str] = set()
    nonspeech: set[str] = set()
    for parent_name in data.get("inherit", []):
        parent = _load(parent_name, chain)
        mapping.update(parent.mapping)
        pause |= parent.pause
        nonspeech |= parent.nonspeech
    for sym, feat in features.items():
        if feat.kind == "pause":
            pause.add(sym)
        elif name == CANONICAL:
            mapping[sym] = (sym,)
        else:
            # a set's own phones with features but no [phones] entry: nearest German phone
            mapping[sym] = (nearest_phone(feat),)
    for sym, value in data.get("phones", {}).items():
        if not isinstance(value, str) or not value.split():
            raise ValueError(f"phone {sym!r}: expected a string of canonical phones")
        mapping[sym] = tuple(value.split())
    pause |= set(data.get("pause", []))
    nonspeech |= set(data.get("nonspeech", []))
    canonical = features if name == CANONICAL else _canonical_features()
    for sym, phones in mapping.items():
        for phone in phones:
            if phone not in canonical and phone != PAUSE:
                raise ValueError(f"phone {sym!r} maps to {phone!r}, which is not canonical "
                                 f"German SAMPA")
    norm = data.get("normalize", {})
    declared = data.get("name", name)
    if declared != name:
        raise ValueError(f"name = {declared!r} differs from the file name {name!r}")
    return PhoneSet(
        name=name,
        description=str(data.get("description", "")),
        language=str(data.get("language", "")),
        priority=int(data.get("priority", 0)),
        mapping=mapping,
        pause=frozenset(pause),
        nonspeech=frozenset(nonspeech),
        strip_suffixes=tuple(norm.get("strip_suffixes", ())),
        split_prefixes=tuple(norm.get("split_prefixes", ())),
        strip_chars=str(norm.get("strip_chars", "")),
        strip_trailing_digits=bool(norm.get("strip_trailing_digits", False)),
        case_insensitive=bool(norm.get("case_insensitive", False)),
        features=features,
    )


def _features(sym: str, spec: dict) -> PhoneFeatures:
    kind = spec["kind"]
    if kind not in KINDS:
        raise ValueError(f"{sym!r}: kind must be one of {KINDS}")
    for key, scale in (("height", HEIGHTS), ("backness", BACKNESS), ("place", PLACES),
                       ("manner", MANNERS), ("lips", LIPS)):
        if key in spec and spec[key] not in scale:
            raise ValueError(f"{sym!r}: {key} {spec[key]!r} is not one of {scale}")
    rounded = bool(spec.get("rounded", False))
    lips = spec.get("lips", "rounded" if kind == "vowel" and rounded else "none")
    return PhoneFeatures(
        kind=kind,
        height=spec.get("height"),
        backness=spec.get("backness"),
        rounded=rounded,
        long=bool(spec.get("long", False)),
        parts=tuple(spec.get("parts", ())),
        place=spec.get("place"),
        manner=spec.get("manner"),
        voiced=bool(spec.get("voiced", False)),
        lips=lips,
        labial=lips != "none",
    )


def _canonical_features() -> dict[str, PhoneFeatures]:
    return _load(CANONICAL, ()).features


def canonical_phones() -> tuple[str, ...]:
    """The canonical German SAMPA phones, pause ``"_"`` included, in file order."""
    return tuple(_canonical_features())


def features(sampa_phone: str) -> PhoneFeatures:
    """Return the articulatory features of a canonical German SAMPA phone.

    Raises
    ------
    UnknownPhoneError
        If ``sampa_phone`` is not canonical German SAMPA.
    """
    try:
        return _canonical_features()[sampa_phone]
    except KeyError:
        raise UnknownPhoneError(
            f"{sampa_phone!r} is not a canonical German SAMPA phone "
            f"(known: {' '.join(_canonical_features())})") from None


# --------------------------------------------------------------------------- features


def feature_distance(a: PhoneFeatures, b: PhoneFeatures) -> float:
    """A dissimilarity of two phones by their features (0 = same features).

    Vowels: steps of height and backness, plus rounding (1) and length (0.5);
    diphthongs also half the distance of their last parts.
    Consonants: half the steps of place, manner (1.5 within a group of look-alike
    manners, else 3), voicing (0.5), lips (1).
    Different kinds are far apart (10).
    """
    if a.kind != b.kind:
        return 10.0
    if a.kind == "pause":
        return 0.0
    if a.kind == "vowel":
        d = _steps(HEIGHTS, a.height, b.height) + _steps(BACKNESS, a.backness, b.backness)
        d += float(a.rounded != b.rounded) + 0.5 * float(a.long != b.long)
        d += 0.5 * float(bool(a.parts) != bool(b.parts))
        if a.parts and b.parts and a.parts[-1] != b.parts[-1]:
            canon = _canonical_features()
            ea, eb = canon.get(a.parts[-1]), canon.get(b.parts[-1])
            d += 0.5 * (feature_distance(ea, eb) if ea and eb else 1.0)
        return d
    d = 0.5 * _steps(PLACES, a.place, b.place) + _manner_distance(a.manner, b.manner)
    d += 0.5 * float(a.voiced != b.voiced) + float(a.lips != b.lips)
    return d


#: Manners that look alike: a full closure, friction, an open sonorant tract.
_MANNER_GROUPS = (frozenset({"plosive", "affricate", "nasal"}),
                  frozenset({"fricative", "affricate"}),
                  frozenset({"lateral", "approximant", "trill", "tap"}))


def _manner_distance(x: str | None, y: str | None) -> float:
    if x == y:
        return 0.0
    if any(x in g and y in g for g in _MANNER_GROUPS):
        return 1.5
    return 3.0


def _steps(scale: Sequence[str], x: str | None, y: str | None) -> float:
    if x is None or y is None:
        return 0.0 if x == y else 2.0
    return float(abs(scale.index(x) - scale.index(y)))


def nearest_phone(feat: PhoneFeatures) -> str:
    """The canonical phone whose features are nearest to ``feat`` (ties: file order)."""
    best, best_d = PAUSE, math.inf
    for sym, f in _canonical_features().items():
        d = feature_distance(feat, f)
        if d < best_d:
            best, best_d = sym, d
    return best


#: Trailing marks removed one at a time when guessing an unknown phone.
_MODIFIERS = "ːˑʰʲʷˠˤ̩̪̥̬̯̃̚ˈˌ'\"0123456789=~^:_-+*"


def guess_phone(label: str, phoneset: PhoneSet | None = None) -> tuple[str, ...] | None:
    """Guess canonical phones for a label the phone set does not know.

    See :func:`explain_guess`, which also says how the guess was made.
    """
    guess = explain_guess(label, phoneset)
    return None if guess is None else guess[0]


def explain_guess(label: str, phoneset: PhoneSet | None = None
                  ) -> tuple[tuple[str, ...], str] | None:
    """Guess canonical phones for an unknown label, and say how.

    Tries, in order: every shipped phone set (the given one first) on the label
    as written; then on the label with diacritics, length and stress marks
    stripped from its end one by one; then with all of them stripped; and
    nothing else: a label is never mapped to its first character (a word such as
    ``mItvOx`` is not /m/; :func:`split_sequence` reads a label that is a sequence
    of phones). The IPA chart set (``lexicon/ipa.toml``) maps its
    symbols by their articulatory features, so an IPA symbol that no specific
    set lists is mapped to the German phone nearest in features.

    Returns
    -------
    (phones, how) or None
        ``how`` is a short phrase for the run's notes, e.g. ``"as in phone set
        radio"`` or ``"by the features of IPA 'ɣ'"``; ``None`` if nothing
        resembles the label.
    """
    sets = ([phoneset] if phoneset is not None else []) + [
        load_phoneset(n) for n in available_phonesets()
        if phoneset is None or n != phoneset.name]
    s = label.strip()
    candidates = [(s, "")]
    while len(s) > 1 and s[-1] in _MODIFIERS:
        s = s[:-1]
        candidates.append((s, f"read as {s!r}"))
    stripped = "".join(c for c in label.strip() if c not in _MODIFIERS)
    if stripped:
        candidates.append((stripped, f"read as {stripped!r}"))
    for cand, how in candidates:
        for ps in sets:
            found = ps.lookup(cand)
            if found is not None and found != (PAUSE,):
                if ps.name == "ipa" and ps.features:
                    by = f"by the features of IPA {cand!r}"
                else:
                    by = f"as in phone set {ps.name}"
                return found, f"{how}, {by}" if how else by
    return None


def split_sequence(label: str, phoneset: PhoneSet
                   ) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """Read a label as a sequence of two or more phones written together.

    A canonical transcription (WebMAUS ``KAN``: ``mItvOx``) or a cluster in a phone
    tier (ARPAbet ``PT`` in "ripped") writes several phones in one label. The label
    is cut into the fewest pieces that ``phoneset`` knows as written (ties: the
    longest first piece, so ``aI`` is one diphthong, not ``a`` + ``I``).

    Returns
    -------
    (pieces, phones) or None
        The label's pieces as written and their canonical phones; ``None`` if the
        label is not such a sequence (fewer than two pieces, or a piece unknown).
    """
    s = label.strip()
    n = len(s)
    if n < 2:
        return None
    best: list[tuple[int, tuple[str, ...]] | None] = [None] * (n + 1)
    best[n] = (0, ())
    for i in range(n - 1, -1, -1):
        for j in range(n, i, -1):          # longest piece first wins ties
            rest = best[j]
            if rest is None or s[i:j].isspace():
                continue
            found = phoneset.lookup(s[i:j])
            if found is None or found == (PAUSE,) or s[i:j] != s[i:j].strip():
                continue
            if best[i] is None or rest[0] + 1 < best[i][0]:  # type: ignore[index]
                best[i] = (rest[0] + 1, (s[i:j],) + rest[1])
    if best[0] is None or best[0][0] < 2:
        return None
    pieces = best[0][1]
    phones: tuple[str, ...] = ()
    for piece in pieces:
        phones += phoneset.lookup(piece) or ()
    return pieces, phones


# --------------------------------------------------------------------------- detection


def detect_phoneset(labels: Iterable[str], *, prefer: Sequence[str] = ()) -> str:
    """Name the shipped phone set that best explains ``labels``.

    Parameters
    ----------
    labels
        Phone labels as they stand in a source.
    prefer
        Phone-set names that win ties (a reader's hint: MBROLA files prefer
        ``mbrola_de``).

    Returns
    -------
    str
        The set that knows the most distinct labels; ties go to the set that
        knows more of them exactly as written, then to ``prefer``, then to the
        higher ``priority``. ``"sampa_de"`` for an utterance without labels.
    """
    distinct = sorted({lab.strip() for lab in labels if lab.strip()})
    if not distinct:
        return CANONICAL
    best: tuple | None = None
    for name in available_phonesets():
        ps = load_phoneset(name)
        known = sum(ps.lookup(lab) is not None for lab in distinct)
        exact = sum(lab in ps.symbols for lab in distinct)
        pref = len(prefer) - prefer.index(name) if name in prefer else 0
        key = (known, exact, pref, ps.priority, name)
        if best is None or key > best:
            best = key
    assert best is not None
    return best[-1]


def coverage(labels: Iterable[str], phoneset: str) -> tuple[int, int]:
    """(known, total) distinct non-empty labels of ``labels`` in ``phoneset``."""
    ps = load_phoneset(phoneset)
    distinct = {lab.strip() for lab in labels if lab.strip()}
    return sum(ps.lookup(lab) is not None for lab in distinct), len(distinct)


# --------------------------------------------------------------------------- canonicalize


#: The phone sets each reader's files are usually written in; the first is the format's
#: prior, the set a file of that format is read in unless its labels clearly say otherwise
#: (:func:`choose_phoneset`); the others win ties among the alternatives. Every reader in
#: :data:`festvis.readers.FORMATS` has an entry (a test checks it).
FORMAT_PHONESETS: dict[str, tuple[str, ...]] = {
    # MBROLA's German voices de1-de8 (the English voices en1/us1 write English SAMPA)
    "pho": ("mbrola_de", "sampa_en"),
    # WebMAUS (German SAMPA); MFA German IPA; ARPAbet and MFA English IPA
    "textgrid": ("webmaus_sampa", "mfa_de_ipa", "arpabet", "mfa_en_ipa"),
    # Festival: the IMS German voices; Festival's English voices use radio
    "festival-segs": ("ims_german", "radio"),
    "est-utt": ("ims_german", "radio"),
    # HTK/HTS labels come mostly from English recipes (CMU ARCTIC, Merlin)
    "htk": ("radio", "arpabet"),
}

#: How the notes name each format's files.
_FORMAT_TITLES = {"pho": "MBROLA .pho", "textgrid": "TextGrid",
                  "festival-segs": "xlabel/Festival .segs", "est-utt": "Festival utterance",
                  "htk": "HTK label"}

#: How many more distinct labels another phone set must know than the format's prior
#: before detection reads a file in that other set. One label the prior lacks is far
#: likelier a typo or a stray symbol (an English ``th`` in a German ``.pho``) than a
#: sign that the whole file is in another alphabet, so it is reported as an unknown
#: phone; two or more that one other set explains mean the file is in that set.
SWITCH_MARGIN = 2


@dataclass(frozen=True)
class PhonesetChoice:
    """The phone set detection picked for a file's labels, and why.

    Attributes
    ----------
    name
        The phone set.
    note
        One line for the run's notes: which set, how many labels it knows, and,
        when it is not the format's prior, which labels the prior does not know.
    """

    name: str
    note: str


def _unknown_labels(ps: PhoneSet, distinct: Sequence[str]) -> list[str]:
    return [lab for lab in distinct if ps.lookup(lab) is None]


def choose_phoneset(labels: Iterable[str], fmt: str | None) -> PhonesetChoice:
    """Pick the phone set of a file's labels, starting from its format's prior.

    Parameters
    ----------
    labels
        Phone labels as they stand in the file.
    fmt
        The reader's format name (``"pho"``, ``"textgrid"`` ...). A format with an
        entry in :data:`FORMAT_PHONESETS` has a prior, its first set.

    Returns
    -------
    PhonesetChoice
        The prior, unless another set knows at least :data:`SWITCH_MARGIN` more
        distinct labels than it (then that set, and the note names the labels the
        prior lacks). A format without a prior gets :func:`detect_phoneset`.
        Labels the chosen set does not know are left to :func:`canonicalize`,
        which reports them as unknown phones.
    """
    distinct = sorted({lab.strip() for lab in labels if lab.strip()})
    usual = FORMAT_PHONESETS.get(fmt or "", ())
    if not usual:
        name = detect_phoneset(distinct)
        known, total = coverage(distinct, name)
        return PhonesetChoice(name, f"phone set detected: {name} ({known} of {total} "
                                    f"distinct labels known)")
    prior = usual[0]
    title = _FORMAT_TITLES.get(fmt or "", fmt)
    best = detect_phoneset(distinct, prefer=usual)
    prior_unknown = _unknown_labels(load_phoneset(prior), distinct)
    best_unknown = _unknown_labels(load_phoneset(best), distinct)
    total = len(distinct)
    if best == prior or len(prior_unknown) - len(best_unknown) < SWITCH_MARGIN:
        return PhonesetChoice(prior, f"phone set detected: {prior}, the usual set of {title} "
                                     f"files ({total - len(prior_unknown)} of {total} "
                                     f"distinct labels known)")
    shown = ", ".join(repr(lab) for lab in prior_unknown[:8])
    if len(prior_unknown) > 8:
        shown += f" and {len(prior_unknown) - 8} more"
    return PhonesetChoice(best, f"phone set detected: {best} ({total - len(best_unknown)} "
                                f"of {total} distinct labels known), not {prior}, the usual "
                                f"set of {title} files, which does not know {shown}")


def _map_unknown(seg: Segment, ps: PhoneSet, name: str, unknown: str,
                 where: str | None) -> tuple[tuple[str, ...], str | None]:
    """The phones of a label the set does not know, or :class:`UnknownPhoneError`.

    A label as written in another set, or by its features (returns the phones and how
    they were guessed); failing that, a sequence of phones (a cluster written as one
    label; returns the phones and ``None``); never a first letter. With
    ``unknown="error"`` the error says which of these would apply.
    """
    guess = explain_guess(seg.label, ps)
    sequence = split_sequence(seg.label, ps) if guess is None else None
    if unknown == "error":
        others = [n for n in available_phonesets()
                  if n != name and load_phoneset(n).lookup(seg.label) is not None]
        hint = f" (known in: {', '.join(others[:4])})" if others else ""
        how = (f"; it reads as the sequence {' '.join(sequence[0])!r}, which "
               f"--unknown warn splits into its phones" if sequence is not None
               else "; choose another set with --phoneset or map it by its "
                    "features with --unknown warn")
        raise UnknownPhoneError(
            f"unknown phone {seg.label!r} in phone set {name}{hint}{how}",
            file=where, line=seg.line)
    if guess is not None:
        return guess
    if sequence is None:
        raise UnknownPhoneError(
            f"unknown phone {seg.label!r} in phone set {name}, and it resembles no "
            f"known phone, so it cannot be mapped by its features; choose another "
            f"set with --phoneset", file=where, line=seg.line)
    return sequence[1], None


def _mapping_notes(split: dict[str, tuple[str, ...]],
                   guessed: dict[str, tuple[tuple[str, ...], str, list[int | None]]],
                   noise: dict[str, int]) -> list[str]:
    """The notes listing every unknown label and how it was read, and the non-speech."""
    notes = []
    for label, phones in split.items():
        notes.append(f"unknown phone {label!r} read as the sequence {' '.join(phones)!r}, "
                     f"its time shared evenly")
    for label, (phones, how, lines) in guessed.items():
        numbered = [f"line {ln}" for ln in lines if ln is not None]
        where = ", ".join(numbered[:20]) or f"{len(lines)} segment(s)"
        if len(numbered) > 20:
            where += f" and {len(numbered) - 20} more"
        notes.append(f"unknown phone {label!r} ({where}) mapped to {' '.join(phones)!r} "
                     f"({how})")
    for label, count in noise.items():
        notes.append(f"non-speech label {label!r} ({count}x) shown as a pause")
    return notes


def canonicalize(utt: Utterance, phoneset: str | None = None,
                 unknown: str = "error") -> Utterance:
    """Fill every segment's ``phone`` with canonical German SAMPA.

    Parameters
    ----------
    utt
        An utterance as a reader returned it (raw labels).
    phoneset
        Name of the labels' phone set; ``None`` uses ``utt.phoneset`` or picks it
        from the format's prior and the labels (:func:`choose_phoneset`) and says so,
        and why, in ``notes``.
    unknown
        ``"error"``: an unknown label raises :class:`UnknownPhoneError` naming the
        phone, the file and the line. ``"warn"``: it is mapped to the nearest
        known phone (:func:`guess_phone`) and listed in ``notes``; it is never
        dropped or made a pause.

    Returns
    -------
    Utterance
        A new utterance with ``phone`` set on every segment (segments whose label
        stands for a phone sequence are split) and ``phoneset`` set.
    """
    if unknown not in UNKNOWN_MODES:
        raise UsageError(f"--unknown must be one of {', '.join(UNKNOWN_MODES)}, not {unknown!r}")
    notes = list(utt.notes)
    name = phoneset or utt.phoneset
    if name is None:
        choice = choose_phoneset(utt.labels(), utt.format)
        name = choice.name
        notes.append(choice.note)
    ps = load_phoneset(name)
    canonical = _canonical_features()
    where = "<stdin>" if utt.source == "-" else utt.source
    out: list[Segment] = []
    guessed: dict[str, tuple[tuple[str, ...], str, list[int | None]]] = {}
    noise: dict[str, int] = {}
    if not utt.transcription:
        _refuse_word_tier(utt, ps, where)
    split: dict[str, tuple[str, ...]] = {}
    for seg in utt.segments:
        if seg.phone is not None and seg.phone in canonical:
            out.append(seg)
            continue
        phones = ps.lookup(seg.label)
        if phones is not None and ps.is_nonspeech(seg.label):
            noise[seg.label.strip()] = noise.get(seg.label.strip(), 0) + 1
        if phones is None and utt.transcription:
            sequence = split_sequence(seg.label, ps)
            if sequence is not None:
                phones = sequence[1]
        if phones is None:
            phones, how = _map_unknown(seg, ps, name, unknown, where)
            if how is not None:
                guessed.setdefault(seg.label, (phones, how, []))[2].append(seg.line)
            else:
                split.setdefault(seg.label, phones)
        out.extend(_split(seg, phones))
    notes += _mapping_notes(split, guessed, noise)
    return replace(utt, segments=out, phoneset=name, notes=notes)


#: A tier whose distinct unknown labels are at least this share of its distinct
#: speech labels, all sequences of phones, holds words or transcriptions, not phones.
WORD_TIER_SHARE = 0.5
#: ... and at least this many distinct labels (a word tier has many distinct words).
WORD_TIER_MIN = 3


def _refuse_word_tier(utt: Utterance, ps: PhoneSet, where: str) -> None:
    """Raise when most labels are sequences of phones: the tier holds words.

    Even ``--unknown warn`` must not read a word tier as phones (each word would
    become one phone); a tier of transcriptions is read as such only when it is
    declared one (:attr:`Utterance.transcription`).
    """
    distinct = sorted({s.label.strip() for s in utt.segments
                       if s.label.strip() and not (s.phone is not None)})
    speech = [lab for lab in distinct if ps.lookup(lab) != (PAUSE,)
              and not ps.is_nonspeech(lab)]
    unknown = [lab for lab in speech if ps.lookup(lab) is None]
    if len(unknown) < max(WORD_TIER_MIN, WORD_TIER_SHARE * len(speech)):
        return
    sequences = [lab for lab in unknown if explain_guess(lab, ps) is None
                 and split_sequence(lab, ps) is not None]
    if len(sequences) < max(WORD_TIER_MIN, WORD_TIER_SHARE * len(speech)):
        return
    tier = f"tier {utt.tier!r}" if utt.tier else "the input"
    example = sequences[0]
    line = next((s.line for s in utt.segments if s.label.strip() == example), None)
    if utt.phone_tiers:
        fix = (f"the aligned phones are in tier {utt.phone_tiers[0]!r}: use --tier "
               f"{utt.phone_tiers[0]}")
    else:
        fix = ("read a tier of phones instead (a tier of canonical transcriptions is split "
               "into phones when it is named KAN, as WebMAUS names it)")
    raise UnknownPhoneError(
        f"{tier} holds words or transcriptions, not phones: {len(sequences)} of "
        f"{len(speech)} distinct labels are sequences of phones (such as {example!r}); "
        f"{fix}", file=where, line=line)


def _split(seg: Segment, phones: tuple[str, ...]) -> list[Segment]:
    if len(phones) == 1:
        return [replace(seg, phone=phones[0])]
    dur = seg.duration
    bounds = [seg.start]
    rest = list(phones)
    t = seg.start
    if rest[0] == "?":
        t += min(GLOTTAL_SPLIT_MAX_S, dur / 3.0)
        bounds.append(t)
        rest = rest[1:]
    share = (seg.end - t) / len(rest)
    for k in range(1, len(rest)):
        bounds.append(t + k * share)
    bounds.append(seg.end)
    return [replace(seg, start=bounds[i], end=bounds[i + 1], phone=p,
                    pitch=seg.pitch if i == len(phones) - 1 else ())
            for i, p in enumerate(phones)]

