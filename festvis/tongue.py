"""The tongue: four articulatory channels beside the six, their targets from phone features.

The paper's model has no tongue (its beads are on the face). festvis adds the tongue as
channels of its own, in mm (:data:`CHANNELS`):

==================== ===============================================================
``tongue_tip_height``  the tip (apex and blade) up, mm
``tongue_tip_advance`` the tip forward, towards the teeth, mm
``tongue_body_height`` the dorsum up, towards the palate, mm
``tongue_body_front``  the dorsum forward (front vowels, palatals); back is negative, mm
==================== ===============================================================

Each is a displacement from the tongue's rest position (the tip on the floor of the mouth
behind the lower incisors, the dorsum about 1 cm under the palate) in the head's axes
(y up, z forward), on top of the jaw, which carries the tongue: the same value raises the
tip by the same amount above a closed or an open jaw. Why four and why these: they are the
two independently controlled parts of the tongue that the visible speech literature and
the articulatory models separate (apex/blade and dorsum: Maeda's 1990 articulatory model
has tip and body parameters, and the EMA studies below track a tip and a dorsum coil),
each in the two directions of
the midsagittal plane; lateral shape and grooving are not visible from outside. The
rendered tongue follows them through a small linear basis on its vertices
(:mod:`festvis.model.tongue_rig`); a model without one shows a neutral tongue.

Targets (``viseme_maps/tongue/targets.toml``; numbers in mm for the bundled head, whose
alveolar ridge is about 19 mm above the resting tip and whose palate is about 10 mm above
the resting dorsum):

* **Vowels**: the body by the vowel's height and backness features, the tongue-body
  reading of the vowel quadrilateral (Ladefoged & Johnson, *A Course in Phonetics*, ch. 4;
  for German, the EMA data of Hoole & Mooshammer 2002, where the dorsum of the tense front
  /i: e:/ is highest and most front, of /u: o:/ high and back, and of /a a:/ lowest, over
  a range of the order of 1 to 1.5 cm each way). Close +7 mm up to open -3.5 mm; front
  +4 mm to back -5 mm. The tip rests behind the lower incisors and follows the body by
  30 % (it is carried by the body, not separately controlled, in vowels).
* **Alveolars** ``t d n l s z`` (and ``ts``): the tip at the alveolar ridge. German /t d
  n l s z/ are apico- or lamino-alveolar (Kohler 1995, *Einführung in die Phonetik des
  Deutschen*, 2nd ed.). The target is 24 mm up, about 5 mm beyond the contact above a
  closed jaw (19 mm): the tip aims past the ridge and the ridge stops it (the "virtual
  target" of lingual stops, Löfqvist & Gracco 2002, JASA 111, 2811-2827), which
  :func:`festvis.model.tongue_rig.limit_tongue` enforces (never above the ridge and
  palate, never through the upper incisors). With a head's tongue rig the target is
  instead ``contact`` = 5 mm past the contact at the target's own jaw (a lower jaw needs
  a higher tip), and the stops, the nasal and the lateral (``t d n l ts``: a central
  closure) hold the tip at the ridge through their whole duration (:func:`hold_contact`),
  as the viseme map holds the lips closed through a bilabial.
* **Dentals** (English ``θ ð``, which festvis maps onto German s z): the tip between the
  teeth, 14 mm forward to just past the incisors' edges and up to their level
  (interdental realisations: Ladefoged & Maddieson 1996, *The Sounds of the World's
  Languages*, ch. 2). Only they may pass the teeth. Which source labels are
  dental is data per phone set, since the canonical phone (s, z) has lost it.
* **Postalveolars** ``S Z tS``: the blade behind the ridge (17 mm up, 2 mm back), the body
  raised a little (Ladefoged & Maddieson 1996, ch. 5). **Palatals** ``C j``: the front
  of the body at the hard palate (+7.5 mm, +4 mm forward). **Velars** ``k g N x``: the back
  of the body at the soft palate (+8 mm, 5 mm back). **Uvular** ``R``: the body back
  (7 mm). **Bilabials, labiodentals, h and the glottal stop** make no lingual gesture.
* **Context**: a consonant keeps part of its context vowel's body (the vowel of its
  corpus viseme: /ala/ the /a/, /ili/ the /i:/): all of it for labials and h, whose
  tongue is free (Öhman 1966, JASA 39, 151-168: the body moves from vowel to vowel
  through the consonant), half for apicals, a third for dorsals, which constrain the body
  most (the degree-of-articulatory-constraint model, Recasens, Pallarès & Fontdevila
  1997, JASA 102, 544-561). The front of a velar moving with its vowel is the fronted /k/
  of /kiː/.
* **Pauses and rest**: all zero (the rest position).

Coarticulation: the same model that moves the six parameters moves the four channels
(:func:`tongue_trajectory`): the targets' values go through the model's own
``trajectory``, each channel in the place of ``jaw1``, so a table model (Cohen-Massaro,
Öhman, CoSi) gives the tongue the coefficients of its jaw column, which those tables set
high for lingual consonants (they need the jaw that carries the tongue) and low for /h/.
The lip-only post-steps (the rounding lead, the lips' and jaw's kinematic limits) do not
apply to the tongue. The tongue cannot go lower than the floor of the mouth: where a model
overshoots (the cubic spline between close key frames), the heights are held at the lowest
target of the table, the open vowels' (:func:`floor_tongue`); the ridge, palate and teeth
above are the head's (:func:`festvis.model.tongue_rig.limit_tongue`).
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from .errors import InputError, UsageError
from .phonesets import features
from .resources import data_dir
from .segments import Segment, Utterance

CHANNELS: tuple[str, ...] = ("tongue_tip_height", "tongue_tip_advance", "tongue_body_height",
                             "tongue_body_front")
#: Unit of every channel.
UNIT = "mm"
TARGETS_FILE = ("tongue", "targets.toml")
#: Phones whose tip closes against the ridge for their whole duration (stops, nasal,
#: lateral; not the grooved fricatives s z), held there by :func:`hold_contact`.
CONTACT_PHONES = ("t", "d", "n", "l", "ts")
#: Seconds over which :func:`hold_contact` fades in before and out after such a phone.
CONTACT_RAMP_S = 0.04
PLACES = ("bilabial", "labiodental", "dental", "alveolar", "postalveolar", "palatal", "velar",
          "uvular", "glottal")


@dataclass(frozen=True)
class TongueTable:
    """The tongue targets of the phone features (see the module docstring), mm.

    Attributes
    ----------
    vowel_height, vowel_front
        Body height / front by the vowel's ``height`` / ``backness`` feature.
    tip_follows_body
        Share of the body's displacement the tip makes in a vowel.
    consonant
        Place -> (tip height, tip advance, body height, body front, context share).
    context_vowel
        Context class (a, i, u, 9) -> canonical vowel.
    dental_labels
        Phone-set name -> source labels that are dental.
    contact
        Place -> mm past the ridge contact the tip aims at (places whose tip closes
        against the ridge); used with a head's tongue rig, which knows where the ridge is.
    """

    vowel_height: dict[str, float]
    vowel_front: dict[str, float]
    tip_follows_body: float
    consonant: dict[str, tuple[float, float, float, float, float]]
    context_vowel: dict[str, str]
    dental_labels: dict[str, frozenset[str]]
    contact: dict[str, float]


def _num(value: Any, where: str, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise InputError(f"{where} must be a number (mm), got {value!r}", file=path)
    return float(value)


def parse_table(raw: dict[str, Any], path: str = "tongue targets") -> TongueTable:
    """Check and convert the TOML table (``InputError`` naming the key)."""
    try:
        vowel = raw["vowel"]
        height = {k: _num(v, f"vowel.body_height.{k}", path)
                  for k, v in vowel["body_height"].items()}
        front = {k: _num(v, f"vowel.body_front.{k}", path)
                 for k, v in vowel["body_front"].items()}
        follow = _num(vowel["tip_follows_body"], "vowel.tip_follows_body", path)
        cons: dict[str, tuple[float, float, float, float, float]] = {}
        contact: dict[str, float] = {}
        for place in PLACES:
            entry = raw["consonant"][place]
            tip, body = entry["tip"], entry["body"]
            if len(tip) != 2 or len(body) != 2:
                raise InputError(f"consonant.{place}: tip and body are [height, advance/front]",
                                 file=path)
            vals = [_num(x, f"consonant.{place}", path) for x in (*tip, *body)]
            share = _num(entry["context"], f"consonant.{place}.context", path)
            if not 0.0 <= share <= 1.0:
                raise InputError(f"consonant.{place}.context must lie in 0..1", file=path)
            cons[place] = (vals[0], vals[1], vals[2], vals[3], share)
            if "contact" in entry:
                contact[place] = _num(entry["contact"], f"consonant.{place}.contact", path)
        ctx = {str(k): str(v) for k, v in raw["context_vowel"].items()}
        dental = {str(k): frozenset(str(x) for x in v)
                  for k, v in raw.get("dental_labels", {}).items()}
    except KeyError as exc:
        raise InputError(f"tongue targets lack {exc.args[0]!r}", file=path) from None
    except (TypeError, AttributeError):
        raise InputError("tongue targets are malformed (see the shipped targets.toml)",
                         file=path) from None
    return TongueTable(height, front, follow, cons, ctx, dental, contact)


@cache
def load_table() -> TongueTable:
    """The shipped tongue targets (``viseme_maps/tongue/targets.toml``)."""
    path = data_dir("viseme_maps").joinpath(*TARGETS_FILE)
    with path.open("rb") as fh:
        return parse_table(tomllib.load(fh), str(path))


def vowel_target(phone: str, table: TongueTable | None = None) -> np.ndarray:
    """The four channels (mm) of a canonical vowel (a diphthong: of its first part)."""
    table = table or load_table()
    f = features(phone)
    if f.kind != "vowel":
        raise UsageError(f"{phone!r} is not a vowel")
    if f.parts:
        f = features(f.parts[0])
    body_h = table.vowel_height[str(f.height)]
    body_f = table.vowel_front[str(f.backness)]
    k = table.tip_follows_body
    return np.array([k * body_h, k * max(body_f, 0.0), body_h, body_f])


def consonant_place(phone: str, dental: bool = False) -> str:
    """The place of a canonical consonant for its tongue (affricates: their second part's,
    ts: s; ``dental``: a dental whatever the phone)."""
    if dental:
        return "dental"
    f = features(phone)
    return str(features(f.parts[-1]).place) if f.parts else str(f.place)


def phone_target(phone: str, context: str | None = None, *, dental: bool = False,
                 table: TongueTable | None = None) -> np.ndarray:
    """The four channels (mm) of a canonical phone in a vowel context.

    Parameters
    ----------
    phone
        Canonical German SAMPA (``"l"``, ``"a:"``, ``"_"``).
    context
        The context class of a consonant viseme (``"a"``, ``"i"``, ``"u"``, ``"9"``) or
        ``None`` (no vowel: the consonant's own targets only).
    dental
        The source phone is dental (English th): the dental place instead of the phone's.
    """
    table = table or load_table()
    f = features(phone)
    if f.kind == "pause":
        return np.zeros(len(CHANNELS))
    if f.kind == "vowel":
        return vowel_target(phone, table)
    place = consonant_place(phone, dental)
    tip_h, tip_a, body_h, body_f, share = table.consonant[place]
    own = np.array([tip_h, tip_a, body_h, body_f])
    if context is None or context not in table.context_vowel:
        return own
    vowel = vowel_target(table.context_vowel[context], table)
    out = own.copy()
    out[2:] = own[2:] + share * vowel[2:]
    if share >= 1.0:  # no lingual gesture: the tongue is the vowel's
        out[:2] = vowel[:2]
    return out


def is_dental(segment: Segment, phoneset: str | None, table: TongueTable | None = None) -> bool:
    """Whether the segment's source label is a dental (per its phone set's list)."""
    table = table or load_table()
    labels = table.dental_labels.get(phoneset or "", frozenset())
    return segment.label in labels


def target_values(targets: Sequence[Any], utt: Utterance, table: TongueTable | None = None,
                  model: Any = None) -> np.ndarray:
    """The tongue channels (K, 4) in mm of each target (key frame) of ``utt``.

    A target realises ``target.part`` (a canonical phone) in its vowel context
    ``target.context``; the rest position ``_`` and pauses are zero. With a ``model`` that
    has a tongue rig, the tip of a place with a ``contact`` entry (the alveolars) aims that
    far past the ridge as the head is at the target (its alpha: a lower jaw needs a
    higher tip; :func:`festvis.model.tongue_rig.tip_contact_mm`), instead of the table's
    fixed height.
    """
    from .model.tongue_rig import tip_contact_mm

    table = table or load_table()
    rig = getattr(model, "tongue_rig", None)
    out = np.zeros((len(targets), len(CHANNELS)))
    cache_: dict[tuple[str, str | None, bool], np.ndarray] = {}
    for i, t in enumerate(targets):
        seg = utt.segments[t.segment] if 0 <= t.segment < len(utt.segments) else None
        dental = seg is not None and t.role == "consonant" and is_dental(seg, utt.phoneset,
                                                                            table)
        part = t.part if t.role in ("consonant", "vowel", "long-vowel", "diphthong") else "_"
        key = (part, t.context, dental)
        if key not in cache_:
            cache_[key] = phone_target(part, t.context, dental=dental, table=table)
        out[i] = cache_[key]
        if rig is not None and t.role == "consonant" and t.alpha is not None:
            over = table.contact.get(consonant_place(part, dental))
            if over is not None:
                out[i, 0] = tip_contact_mm(model, t.alpha, out[i]) + over
    return out


def floor_tongue(values: np.ndarray, table: TongueTable | None = None) -> np.ndarray:
    """Tongue channels (T, 4) mm with the tip and body no lower than the table's lowest
    target heights (the open vowels: the tongue on the floor of the mouth)."""
    table = table or load_table()
    body = min(table.vowel_height.values())
    tip = min([table.tip_follows_body * body, *(c[0] for c in table.consonant.values())])
    out = np.array(values, dtype=float)
    out[:, 0] = np.maximum(out[:, 0], tip)
    out[:, 2] = np.maximum(out[:, 2], body)
    return out


def hold_contact(tongue: np.ndarray, alpha: np.ndarray, times: np.ndarray,
                 segments: Sequence[Segment], model: Any,
                 ramp_s: float = CONTACT_RAMP_S) -> np.ndarray:
    """The tip at the ridge in every frame of a ``t d n l ts`` (a head with a tongue rig).

    The tongue's counterpart of the lips held closed through a bilabial: these phones
    close the oral tract (or, /l/, its midline) with the tip against the ridge for their
    whole duration, which a blend of key frames need not do. The tip height ``h`` is moved
    the share ``k(t)`` of the way up to ``contact(t)``, the height that touches the ridge
    at that frame's jaw (:func:`festvis.model.tongue_rig.tip_contact_mm`), with ``k`` 1
    over the segment, a raised cosine over ``ramp_s`` s on each side and 0 elsewhere
    (where the tip is left as it is): continuous, and only ever raising the tip.
    """
    from .model.tongue_rig import tip_contact_mm

    out = np.array(tongue, dtype=float)
    if getattr(model, "tongue_rig", None) is None or not len(out):
        return out
    t = np.asarray(times, dtype=float)
    k = np.zeros(len(t))
    for s in segments:
        if s.phone not in CONTACT_PHONES or s.end <= s.start:
            continue
        before = np.clip((t - (s.start - ramp_s)) / ramp_s, 0.0, 1.0)
        after = np.clip(((s.end + ramp_s) - t) / ramp_s, 0.0, 1.0)
        w = np.minimum(0.5 - 0.5 * np.cos(np.pi * before), 0.5 - 0.5 * np.cos(np.pi * after))
        k = np.maximum(k, w)
    if not k.any():
        return out
    contact = np.asarray(tip_contact_mm(model, alpha, out), dtype=float)
    tip = out[:, 0].copy()
    out[:, 0] = np.maximum(tip, tip + k * (contact - tip))
    return out


def tongue_trajectory(coart: Any, segments: Sequence[Segment], targets: Sequence[Any],
                      values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The tongue channels (T, 4) in mm at ``times`` (s), coarticulated by ``coart``.

    Each channel is run through the model's own ``trajectory`` in the place of all six
    parameters (so with the model's ``jaw1`` coefficients, read from column 0); see the
    module docstring.

    Raises
    ------
    UsageError
        If the model returns anything but finite (T, 6) values.
    """
    from dataclasses import replace

    from .parameters import PARAMS

    t = np.asarray(times, dtype=float)
    out = np.zeros((len(t), len(CHANNELS)))
    if not len(targets):
        return out
    name = getattr(coart, "name", type(coart).__name__)
    for c in range(len(CHANNELS)):
        keys = []
        for k, tg in enumerate(targets):
            a = np.full(len(PARAMS), values[k, c])
            a.setflags(write=False)
            keys.append(replace(tg, alpha=a))
        traj = np.asarray(coart.trajectory(segments, keys, t), dtype=float)
        if traj.shape != (len(t), len(PARAMS)) or not np.all(np.isfinite(traj)):
            raise UsageError(f"coarticulation model {name!r} returned an invalid tongue "
                             f"trajectory (shape {traj.shape})")
        out[:, c] = traj[:, 0]
    return out


__all__ = ["CHANNELS", "CONTACT_PHONES", "UNIT", "TongueTable", "consonant_place",
           "floor_tongue", "hold_contact", "is_dental",
           "load_table",
           "parse_table",
           "phone_target", "target_values", "tongue_trajectory", "vowel_target"]
