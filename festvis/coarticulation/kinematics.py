"""Human speeds: velocity and acceleration limits on the lips and the jaw, in mm.

Every coarticulation model interpolates targets; none of them knows how fast a lip
can move, and a model that passes through held targets (a bilabial closed over its
whole occlusion) can jump several millimetres between two 10 ms frames at the
release. :func:`limit_kinematics` is the shared post-step that
:func:`festvis.curves.compute_curves` applies to the trajectory of *every* model
(built-in or plug-in): it changes alpha as little as possible so that four
geometric measures of the head (:mod:`festvis.model.measures`) move no faster and
accelerate no harder than measured human articulators do.

How
---
The four measures are (nearly) linear in alpha (``p = p_mean + M alpha``; aperture
and protrusion exactly, width and jaw opening up to the direction of a distance).
For each measure ``m_k`` (one value per frame) the closest sequence ``x_k`` in the
weighted L1 sense is found that obeys

    |x[k+1] - x[k]| <= v * dt,    |(x[k+1] - x[k]) / dt - (x[k] - x[k-1]) / dt| <= a * dt

(a linear programme, solved by the HiGHS that SciPy ships, handed the model
directly: :mod:`festvis.coarticulation._highs`). The L1
distance leaves every frame that is already humanly possible exactly as the model
made it and changes only the frames around a too-fast movement. Frames inside a
held lip-contact target (the closure of p b m pf, the lip-teeth contact of f v,
see :func:`contact_frames`) weigh :attr:`KinematicLimits.contact_weight` times
more, so the movement into and out of the contact is moved in time around it, not
into it: the lips stay closed in every frame of a bilabial and the lower lip on
the teeth in every frame of f and v; a vowel squeezed between two contacts is
undershot instead, as in fast human speech. The change of the measures is then taken
back into alpha with the least-squares inverse of the measures' Jacobian (a few
fixed-point steps, re-measuring each time); channels that do not move these
measures (the larynx, a tongue) are left alone. Bounded acceleration also means
no corners: a movement leaves a held target with a velocity that grows over at
least ``v / a`` seconds (25 ms for the lip aperture).

The limits (:data:`DEFAULT_LIMITS`)
-----------------------------------
Measured on real speakers (magnetometer, EMA, X-ray microbeam), in mm/s and mm/s²:

- Lip aperture (upper to lower lip): both lips are near their peak velocity at the
  instant of bilabial closure, the lower lip faster than the upper (Löfqvist &
  Gracco 1997, "Lip and jaw kinematics in bilabial stop consonant production",
  JSLHR 40: 877-893; Löfqvist 2005, JASA 117: 858-878). Peak lower-lip speeds of
  the order of 100-200 mm/s and upper-lip speeds of about half that add up to an
  aperture velocity of about 250 mm/s in normal-rate speech: 250 mm/s, i.e. 2.5 mm
  per 10 ms frame (the issue's bound is 3 mm).
- Jaw opening (interincisal distance): the jaw is slower than the lower lip in
  approaching its targets (Birkholz & Hoole 2012, "Intrinsic velocity differences
  of lip and jaw movements", Interspeech 2012: 2017-2020); jaw peak speeds of about
  100-150 mm/s: 200 mm/s, 2.0 mm per 10 ms (the bound is 2.5 mm).
- Lip width (corner to corner): the mouth corners are slower than the lower lip
  and faster backwards (spreading, rounding release) than forwards (Birkholz &
  Hoole 2012): 200 mm/s for both corners together.
- Lip protrusion: rounding gestures of 5-8 mm within 100-150 ms (peak speeds
  below 100 mm/s): 150 mm/s.

Accelerations follow from the same movements: a smooth (minimum-jerk) stroke of
amplitude ``A`` and peak velocity ``v`` lasts ``T = 1.875 A / v`` and peaks at
``5.77 A / T^2``, about ``1.6 v^2 / A``: the 15 mm lip opening of /a/ at 250 mm/s
gives about 7 m/s², the 10 mm jaw opening at 200 mm/s about 6.6 m/s², a 6 mm
protrusion at 150 mm/s about 6 m/s². Real strokes are less symmetric than a
minimum-jerk one, so the limits leave a margin: 10 m/s² for the lips and 8 m/s²
for the heavier jaw (1.0 and 0.8 mm per (10 ms)²).

The limits are on measures in mm, not on a head's parameters, so they hold for
any head model that has the measures' landmarks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UsageError

if TYPE_CHECKING:  # pragma: no cover
    from ..model import ArticulatoryModel
    from ..visemes import Target


@dataclass(frozen=True)
class MeasureLimit:
    """How fast one measure may change.

    Attributes
    ----------
    measure
        One of :data:`LIMITED_MEASURES`.
    velocity
        Largest speed, mm/s.
    acceleration
        Largest acceleration, mm/s².
    """

    measure: str
    velocity: float
    acceleration: float

    def __post_init__(self) -> None:
        if self.measure not in LIMITED_MEASURES:
            raise UsageError(f"kinematic limit on {self.measure!r}: limits apply to "
                             f"{', '.join(LIMITED_MEASURES)}")
        for what, value in (("velocity", self.velocity), ("acceleration", self.acceleration)):
            if not (np.isfinite(value) and value > 0):
                raise UsageError(f"kinematic limit on {self.measure}: {what} must be a "
                                 f"positive number, not {value!r}")


#: The measures that are limited (names as in :data:`festvis.model.MEASURES`).
LIMITED_MEASURES: tuple[str, ...] = ("lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm",
                                     "jaw_opening_mm")

#: Limits from measured kinematics (see the module docstring for the sources).
DEFAULT_LIMITS: tuple[MeasureLimit, ...] = (
    MeasureLimit("lip_aperture_mm", velocity=250.0, acceleration=10_000.0),
    MeasureLimit("lip_width_mm", velocity=200.0, acceleration=10_000.0),
    MeasureLimit("lip_protrusion_mm", velocity=150.0, acceleration=10_000.0),
    MeasureLimit("jaw_opening_mm", velocity=200.0, acceleration=8_000.0),
)


@dataclass(frozen=True)
class KinematicLimits:
    """The limits :func:`limit_kinematics` enforces.

    Attributes
    ----------
    limits
        One :class:`MeasureLimit` per limited measure (a measure without one is free).
    contact_weight
        How much more a frame inside a held lip-contact target (:func:`contact_frames`)
        weighs than any other frame when the trajectory is changed (large: the
        closure is kept, the movement into and out of it is moved).
    iterations
        Fixed-point steps taking the measures' change back into alpha.
    rate
        Frames/s of the grid the limits are enforced on (:func:`limit_trajectory`),
        besides the video frames themselves: the motion is limited between the
        video frames too, so the curves do not depend on the frame rate (a 25
        frames/s video shows every fourth frame of the 100 frames/s one).
    """

    limits: tuple[MeasureLimit, ...] = field(default=DEFAULT_LIMITS)
    contact_weight: float = 10_000.0
    iterations: int = 4
    rate: float = 100.0

    def __post_init__(self) -> None:
        names = [lim.measure for lim in self.limits]
        if len(set(names)) != len(names):
            raise UsageError(f"kinematic limits name a measure twice: {names}")
        if not self.contact_weight >= 1.0:
            raise UsageError("kinematic limits: contact_weight must be at least 1")
        if not 1 <= self.iterations <= 50:
            raise UsageError("kinematic limits: iterations must be 1 .. 50")
        if not 10.0 <= self.rate <= 2000.0:
            raise UsageError("kinematic limits: rate must be 10 .. 2000 frames/s")

    def get(self, measure: str) -> MeasureLimit | None:
        """The limit of ``measure``, or ``None``."""
        return next((lim for lim in self.limits if lim.measure == measure), None)


#: The limits every curve gets unless told otherwise.
DEFAULT_KINEMATICS = KinematicLimits()


# --------------------------------------------------------------------------- measures


def signed_measures(model: ArticulatoryModel, alpha: np.ndarray) -> np.ndarray:
    """The limited measures (mm) of ``alpha`` (T, K): array (T, 4), columns as
    :data:`LIMITED_MEASURES`.

    The formulas of :mod:`festvis.model.measures` on the landmarks alone (a test
    checks that they agree), except that the lip aperture keeps its sign
    (negative: the lips press together), so that it is linear in alpha and a
    release from pressed lips counts its whole movement.
    """
    names = ("lip_upper_inner_mid", "lip_lower_inner_mid", "lip_corner_left",
             "lip_corner_right", "lip_upper_outer_mid", "lip_lower_outer_mid", "nose_root",
             "upper_incisor", "lower_incisor")
    idx = [model.landmark(n) for n in names]
    a = np.asarray(alpha, dtype=float)
    pts = model.mean[idx] + np.tensordot(a, model.basis[:, idx], axes=(-1, 0))
    up, lo, left, right, uo, lo_out, nose, ui, li = (pts[..., i, :] for i in range(9))
    aperture = up[..., 1] - lo[..., 1]
    width = np.linalg.norm(left - right, axis=-1)
    protrusion = 0.5 * (uo[..., 2] + lo_out[..., 2]) - nose[..., 2]
    jaw = np.linalg.norm(ui - li, axis=-1)
    return np.stack([aperture, width, protrusion, jaw], axis=-1) * 10.0


def _jacobian(model: ArticulatoryModel, alpha0: np.ndarray) -> np.ndarray:
    """d measures / d alpha at ``alpha0`` (4, K), by central differences."""
    k = alpha0.shape[-1]
    h = 1e-3
    probe = np.repeat(alpha0[None, :], 2 * k, axis=0)
    probe[np.arange(k), np.arange(k)] += h
    probe[k + np.arange(k), np.arange(k)] -= h
    m = signed_measures(model, probe)
    return ((m[:k] - m[k:]) / (2 * h)).T


# --------------------------------------------------------------------------- one measure


def limit_sequence(values: np.ndarray, times: np.ndarray, velocity: float,
                   acceleration: float, weights: np.ndarray | None = None) -> np.ndarray:
    """The sequence nearest to ``values`` (weighted L1) within the velocity and
    acceleration limits.

    Parameters
    ----------
    values
        One measure at each frame, mm, shape (T,).
    times
        Strictly increasing frame times, s, shape (T,).
    velocity, acceleration
        Limits in mm/s and mm/s².
    weights
        Cost of changing each frame (default 1).

    Returns
    -------
    ndarray (T,)
        ``values`` itself where it already obeys the limits.
    """
    x0 = np.asarray(values, dtype=float)
    t = np.asarray(times, dtype=float)
    n = len(x0)
    if n < 2:
        return x0.copy()
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("times must be strictly increasing")
    vel_ok = np.all(np.abs(np.diff(x0)) <= velocity * dt + 1e-9)
    acc = np.diff(np.diff(x0) / dt) if n > 2 else np.zeros(0)
    span = 0.5 * (dt[1:] + dt[:-1]) if n > 2 else np.zeros(0)
    if vel_ok and np.all(np.abs(acc) <= acceleration * span + 1e-9):
        return x0.copy()
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    bad = np.zeros(n, dtype=bool)
    fast = np.abs(np.diff(x0)) > velocity * dt + 1e-9
    bad[:-1] |= fast
    bad[1:] |= fast
    if n > 2:
        hard = np.abs(acc) > acceleration * span + 1e-9
        bad[1:-1] |= hard
    # Only the frames around a too-fast movement change (the L1 distance keeps the
    # rest), so each stretch of WINDOW_S around the violations is solved alone,
    # its first and last two frames kept: the cost grows with the violations, not
    # with the length of the utterance.
    out = x0.copy()
    margin = WINDOW_S
    for lo, hi in _windows(t, bad, margin):
        keep = (lo > 0, hi < n - 1)
        part = _solve_window(x0[lo:hi + 1], t[lo:hi + 1], velocity, acceleration,
                             w[lo:hi + 1], keep)
        if part is None:  # pragma: no cover - pinned ends that cannot be joined
            return _solve_window(x0, t, velocity, acceleration, w, (False, False))
        out[lo:hi + 1] = part
    return out


#: Seconds of context solved on each side of a too-fast movement.
WINDOW_S = 0.3


def _windows(t: np.ndarray, bad: np.ndarray, margin: float) -> list[tuple[int, int]]:
    """Merged index ranges reaching ``margin`` seconds around each flagged frame."""
    spans: list[tuple[int, int]] = []
    for k in np.flatnonzero(bad):
        lo = int(np.searchsorted(t, t[k] - margin, side="left"))
        hi = int(np.searchsorted(t, t[k] + margin, side="right")) - 1
        if spans and lo <= spans[-1][1] + 2:
            spans[-1] = (spans[-1][0], max(spans[-1][1], hi))
        else:
            spans.append((lo, hi))
    return spans


def _solve_window(x0: np.ndarray, t: np.ndarray, velocity: float, acceleration: float,
                  w: np.ndarray, keep: tuple[bool, bool]) -> np.ndarray | None:
    """The weighted-L1 nearest sequence within the limits; ``keep`` pins the first
    (last) two frames to their values (``None`` if that is infeasible)."""
    from ._highs import solve_lp

    n = len(x0)
    pinned = ([0, 1] if keep[0] else []) + ([n - 2, n - 1] if keep[1] else [])
    x = solve_lp(window_lp(x0, t, velocity, acceleration, w, pinned))
    if x is None:
        if pinned:
            return None
        raise RuntimeError(  # pragma: no cover - always feasible without pins
            "kinematic limits: the solver found no solution")
    return x[:n]


def window_lp(x0: np.ndarray, t: np.ndarray, velocity: float, acceleration: float,
              w: np.ndarray, pinned: Sequence[int] = ()):
    """The LP of one window (a :class:`festvis.coarticulation._highs.SparseLP`).

    Variables ``x`` (n) and ``e`` (n), ``|x - x0| <= e``, minimise ``sum w e``; rows, in
    this order: ``x - e <= x0``, ``-x - e <= -x0``, ``+-D1 x <= v`` (velocity, ``D1 x``
    the differences over ``dt``), ``+-D2 x <= a span`` (acceleration, ``D2`` the second
    differences). The frames ``pinned`` keep their values. The matrix is written
    straight in compressed-column form (each x column holds at most eight entries,
    each e column two), the form HiGHS takes.
    """
    from ._highs import SparseLP

    n = len(x0)
    dt = np.diff(t)
    span = 0.5 * (dt[1:] + dt[:-1])
    inv = 1.0 / dt
    j = np.arange(n)
    # (row, column, value) triplets, block by block
    rows = [j, n + j, j, n + j]
    cols = [j, j, n + j, n + j]
    vals = [np.ones(n), -np.ones(n), -np.ones(n), -np.ones(n)]
    i = np.arange(n - 1)
    d1 = (-1.0 / dt, 1.0 / dt)  # row i: (x[i+1] - x[i]) / dt[i]
    for sign, first in ((1.0, 2 * n), (-1.0, 3 * n - 1)):
        for m in range(2):
            rows.append(first + i)
            cols.append(i + m)
            vals.append(d1[m] if sign > 0 else -d1[m])
    rhs = [x0, -x0, np.full(n - 1, velocity), np.full(n - 1, velocity)]
    if n > 2:
        k = np.arange(n - 2)
        d2 = (inv[:-1], -(inv[:-1] + inv[1:]), inv[1:])
        for sign, first in ((1.0, 4 * n - 2), (-1.0, 5 * n - 4)):
            for m in range(3):
                rows.append(first + k)
                cols.append(k + m)
                vals.append(d2[m] if sign > 0 else -d2[m])
        rhs += [acceleration * span, acceleration * span]
    row = np.concatenate(rows)
    col = np.concatenate(cols)
    order = np.lexsort((row, col))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(col, minlength=2 * n))])
    lower = np.concatenate([np.full(n, -np.inf), np.zeros(n)])
    upper = np.full(2 * n, np.inf)
    for p in pinned:
        lower[p] = upper[p] = float(x0[p])
    return SparseLP(cost=np.concatenate([np.zeros(n), w]), indptr=indptr.astype(np.int32),
                    indices=row[order].astype(np.int32), data=np.concatenate(vals)[order],
                    upper=np.concatenate(rhs), lower_x=lower, upper_x=upper)


# --------------------------------------------------------------------------- alpha


#: What the lips do in the phones whose held targets are kept (see :func:`contact_frames`).
CONTACT_LIPS = ("closure", "labiodental")


def contact_frames(targets: Sequence[Target], times: np.ndarray) -> np.ndarray:
    """True for each time inside a held lip-contact target (p b m pf: closure; f v:
    lower lip on the teeth), span ``[time, end]``.

    Other held targets (a vowel's plateau) are ordinary frames: where a closure
    follows a vowel too closely for human speeds, the vowel is undershot, not the
    closure.
    """
    from ..phonesets import features

    t = np.asarray(times, dtype=float)
    mask = np.zeros(len(t), dtype=bool)
    for target in targets:
        if target.held and _lips(features, target.phone) in CONTACT_LIPS:
            mask |= (t >= target.time - 1e-9) & (t <= target.end + 1e-9)
    return mask


def _lips(features, phone: str | None) -> str:
    try:
        return features(phone).lips if phone else "none"
    except Exception:  # a phone outside the canonical set: not a contact
        return "none"


def limit_kinematics(alpha: np.ndarray, times: np.ndarray, model: ArticulatoryModel,
                     targets: Sequence[Target] = (),
                     limits: KinematicLimits | None = None) -> np.ndarray:
    """Change a trajectory as little as possible so that the lips and the jaw move at
    human speeds.

    Parameters
    ----------
    alpha
        The coarticulation model's parameters at ``times``, shape (T, K).
    times
        Frame times in seconds, strictly increasing, shape (T,).
    model
        The articulatory model whose measures are limited.
    targets
        The key frames; frames inside held targets are kept (see the module text).
    limits
        What to enforce (default :class:`KinematicLimits`).

    Returns
    -------
    ndarray (T, K)
        alpha whose measures of :data:`LIMITED_MEASURES` obey the limits (up to the
        small non-linearity of the width and jaw measures, well under 0.05 mm).
    """
    limits = limits or KinematicLimits()
    alpha = np.asarray(alpha, dtype=float)
    t = np.asarray(times, dtype=float)
    if len(t) < 2 or not limits.limits:
        return alpha.copy()
    weights = np.where(contact_frames(targets, t), limits.contact_weight, 1.0)
    current = signed_measures(model, alpha)
    goal = current.copy()
    for j, name in enumerate(LIMITED_MEASURES):
        lim = limits.get(name)
        if lim is not None:
            goal[:, j] = limit_sequence(current[:, j], t, lim.velocity, lim.acceleration,
                                        weights)
    if np.array_equal(goal, current):
        return alpha.copy()
    # the Jacobian at the neutral shape: the same for every utterance and frame rate
    pinv = np.linalg.pinv(_jacobian(model, np.zeros(alpha.shape[1])), rcond=1e-6)  # (K, 4)
    out = alpha.copy()
    for _ in range(limits.iterations):
        out = out + (goal - current) @ pinv.T
        current = signed_measures(model, out)
    return out


def limit_trajectory(trajectory: Callable[[np.ndarray], np.ndarray], times: np.ndarray,
                     model: ArticulatoryModel, targets: Sequence[Target] = (),
                     limits: KinematicLimits | None = None,
                     end: float | None = None) -> np.ndarray:
    """A model's trajectory at ``times``, limited on a fine grid that holds them.

    Parameters
    ----------
    trajectory
        ``times -> alpha`` (T, K): the coarticulation model's trajectory.
    times
        Frame times in seconds, strictly increasing.
    model, targets, limits
        As for :func:`limit_kinematics`.
    end
        End of the utterance in seconds (default: the last time); the grid spans
        ``0 .. end`` whatever the frame rate.

    Returns
    -------
    ndarray (len(times), K)
        The limited alpha at ``times``. The grid is ``times`` together with every
        multiple of ``1 / limits.rate`` within them, so that frame rates whose
        frames lie on that grid (25, 50 and 100 frames/s at the default 100)
        show the very same motion at their common frames.
    """
    limits = limits or KinematicLimits()
    t = np.asarray(times, dtype=float)
    if len(t) < 2:
        return np.asarray(trajectory(t), dtype=float)
    stop = max(float(t[-1]) if end is None else float(end), float(t[-1]))
    start = min(0.0, float(t[0]))
    fine = np.arange(np.floor(start * limits.rate), np.ceil(stop * limits.rate) + 1)
    fine = fine / limits.rate
    fine = fine[(fine >= start - 1e-9) & (fine <= stop + 1e-9)]
    # drop grid points within a microsecond of a frame (the frame stands for them)
    pos = np.clip(np.searchsorted(t, fine), 1, len(t) - 1)
    gap = np.minimum(np.abs(fine - t[pos - 1]), np.abs(fine - t[pos]))
    near = gap > 1e-6
    grid = np.union1d(t, fine[near])
    index = np.searchsorted(grid, t)
    alpha = np.asarray(trajectory(grid), dtype=float)
    return limit_kinematics(alpha, grid, model, targets, limits)[index]


__all__ = ["DEFAULT_KINEMATICS", "DEFAULT_LIMITS", "LIMITED_MEASURES", "KinematicLimits",
           "MeasureLimit",
           "contact_frames", "limit_kinematics", "limit_sequence", "limit_trajectory",
           "signed_measures"]
