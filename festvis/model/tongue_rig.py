"""How the render mesh's tongue follows the tongue channels, and where the mouth stops it.

A model may carry a tongue rig: a small linear basis on its tongue vertices,

    v_j(alpha, c) = v_j(alpha) + sum_k c_k B_kj        (cm; c in mm, B in cm per mm),

added to the vertices the articulatory parameters give (the tongue already rides on the
jaw through the render binding, so the channels move it on top of the jaw). The render is
then still linear in (alpha, c): :meth:`festvis.model.ArticulatoryModel.render_vertices`
takes the ten channels, and the normals stay a quadratic form. A model without a rig (an
older file, or ``build-model`` on a corpus without tongue data) renders the tongue where
its binding puts it: the neutral tongue, moving with the jaw only.

The rig also records where the mouth stops the tongue (:func:`limit_tongue`): the tip
stays under the alveolar ridge and palate, behind the upper incisors while it is above
their edge (only between the edges of the teeth, where the dentals put it, may it pass
them), and the dorsum under the palate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The limits of :attr:`TongueRig.limits`, in this order (cm, head axes, skull-fixed).
LIMITS = ("tip_max_y", "tip_max_z", "dental_max_z", "incisor_edge_y", "body_max_y")


@dataclass(frozen=True, eq=False)
class TongueRig:
    """A linear tongue basis on a model's render vertices, with its limits.

    Attributes
    ----------
    channels : tuple of str
        Channel names (:data:`festvis.tongue.CHANNELS`).
    vertices : (Vt,) int64
        The render vertices the basis moves (the tongue).
    basis : (C, Vt, 3) float64
        Displacement of those vertices per mm of each channel, cm.
    reference : (2,) int64
        Index into ``vertices`` of the tip and of the top of the dorsum.
    limits : (5,) float64
        :data:`LIMITS` in cm: the highest the tip may go (the ridge's underside), the
        furthest forward it may go above the incisors' edge (their lingual face), the
        furthest forward between the teeth (just past their edges), the height of the
        upper incisors' edge, and the highest the dorsum may go (the palate).
    """

    channels: tuple[str, ...]
    vertices: np.ndarray
    basis: np.ndarray
    reference: np.ndarray
    limits: np.ndarray

    def limit(self, name: str) -> float:
        """One of :data:`LIMITS`, cm."""
        return float(self.limits[LIMITS.index(name)])

    def full_basis(self, n_vertices: int) -> np.ndarray:
        """The basis on all render vertices (C, V, 3), zero off the tongue."""
        out = np.zeros((len(self.channels), n_vertices, 3))
        out[:, self.vertices] = self.basis
        return out


def limit_tongue(tongue: np.ndarray, alpha: np.ndarray, model) -> np.ndarray:
    """Tongue channels (T, 4) in mm with the tip and dorsum kept inside the mouth.

    Each frame's tip and dorsum (the rig's reference vertices, carried by the jaw through
    ``alpha`` (T, 6)) may not rise above the ridge / palate; the tip may not come forward
    of the upper incisors' lingual face while it is above their edge, nor past their edge
    otherwise. The channel is lowered (or pulled back) just enough: the tongue stops at
    the contact, as a real one does. Models without a rig return ``tongue`` unchanged.
    """
    rig: TongueRig | None = getattr(model, "tongue_rig", None)
    tongue = np.array(tongue, dtype=float)
    if rig is None or not len(tongue):
        return tongue
    tip_v, body_v = (int(rig.vertices[i]) for i in rig.reference)
    alpha = np.asarray(alpha, dtype=float)
    carried = model.render_mean[[tip_v, body_v]] + np.einsum(
        "tp,pvc->tvc", alpha, model.render_basis[:, [tip_v, body_v]])  # (T, 2, 3)
    b_tip = rig.basis[:, rig.reference[0]]  # (C, 3)
    b_body = rig.basis[:, rig.reference[1]]

    def cap(pos: np.ndarray, row: np.ndarray, ch: int, axis: int, top: np.ndarray) -> None:
        # lower channel ch until pos + tongue . row stays <= top along axis
        per = row[ch, axis]
        if per <= 0:
            return
        other = tongue @ row[:, axis] - tongue[:, ch] * per
        tongue[:, ch] = np.minimum(tongue[:, ch], (top - pos[:, axis] - other) / per)

    cap(carried[:, 0], b_tip, 0, 1, np.full(len(tongue), rig.limit("tip_max_y")))
    cap(carried[:, 1], b_body, 2, 1, np.full(len(tongue), rig.limit("body_max_y")))
    tip_y = carried[:, 0, 1] + tongue @ b_tip[:, 1]
    front = np.where(tip_y > rig.limit("incisor_edge_y"), rig.limit("tip_max_z"),
                     rig.limit("dental_max_z"))
    cap(carried[:, 0], b_tip, 1, 2, front)
    return tongue





def transfer_rig(rig: TongueRig | None, base, new,
                 vertex_map: np.ndarray | None = None) -> TongueRig | None:
    """The rig of ``base`` for ``new``, a head deformed from it (individualized).

    ``vertex_map`` (V_new,): the base render vertex each new one is (a texture seam
    duplicates vertices); default: the same vertices. The basis (mm are mm) carries over
    through it; the limits, positions of the teeth and palate, move with the upper incisor
    (the ``upper_incisor`` point of the mean shape, in y and z). ``None`` where a head lacks
    that point or the map is not of the base's vertices: the new head then has a neutral
    tongue.
    """
    vm = np.arange(base.n_vertices) if vertex_map is None else np.asarray(vertex_map)
    if rig is None or len(vm) != new.n_vertices or (len(vm) and vm.max() >= base.n_vertices) \
            or "upper_incisor" not in base.landmarks or "upper_incisor" not in new.landmarks:
        return None
    row = np.full(base.n_vertices, -1)
    row[rig.vertices] = np.arange(len(rig.vertices))
    new_vertices = np.flatnonzero(row[vm] >= 0)
    rows = row[vm[new_vertices]]
    reference = []
    for r in rig.reference:
        hit = np.flatnonzero(rows == r)
        if not len(hit):
            return None
        reference.append(int(hit[0]))
    ui = "upper_incisor"
    shift = new.mean[new.landmarks[ui]] - base.mean[base.landmarks[ui]]
    axis = {"tip_max_y": 1, "tip_max_z": 2, "dental_max_z": 2, "incisor_edge_y": 1,
            "body_max_y": 1}
    limits = np.array([rig.limit(n) + shift[axis[n]] for n in LIMITS])
    return TongueRig(channels=rig.channels, vertices=new_vertices.astype(np.int64),
                     basis=rig.basis[:, rows], reference=np.array(reference, dtype=np.int64),
                     limits=limits)


def tip_contact_mm(model, alpha: np.ndarray, tongue: np.ndarray) -> np.ndarray | float:
    """The tip height channel (mm) at which the tip touches the ridge, for parameters
    ``alpha`` (..., 6) and the other channels of ``tongue`` (..., 4); ``nan`` without a rig."""
    rig: TongueRig | None = getattr(model, "tongue_rig", None)
    if rig is None:
        return float("nan")
    v = int(rig.vertices[rig.reference[0]])
    b = rig.basis[:, rig.reference[0], 1]
    others = np.array(tongue, dtype=float)
    others[..., 0] = 0.0
    y = model.render_mean[v, 1] + np.asarray(alpha, dtype=float) @ model.render_basis[:, v, 1]
    out = (rig.limit("tip_max_y") - y - others @ b) / b[0]
    return float(out) if np.ndim(out) == 0 else out


def tip_ridge_gap_mm(tongue: np.ndarray, alpha: np.ndarray, model) -> np.ndarray | None:
    """How far (mm) the tongue tip is below the ridge at each frame; ``None`` without a rig.

    0 is contact (the tip at :data:`LIMITS` ``tip_max_y``, where :func:`limit_tongue`
    stops it).
    """
    rig: TongueRig | None = getattr(model, "tongue_rig", None)
    if rig is None:
        return None
    v = int(rig.vertices[rig.reference[0]])
    alpha = np.asarray(alpha, dtype=float)
    y = (model.render_mean[v, 1] + alpha @ model.render_basis[:, v, 1]
         + np.asarray(tongue, dtype=float) @ rig.basis[:, rig.reference[0], 1])
    return np.maximum(rig.limit("tip_max_y") - y, 0.0) * 10.0
__all__ = ["LIMITS", "TongueRig", "limit_tongue", "tip_contact_mm", "tip_ridge_gap_mm",
           "transfer_rig"]
