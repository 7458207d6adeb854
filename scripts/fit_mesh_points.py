"""Fit the face-mesh combinations of ``--auto``'s frontal points on renders of the bundled head.

Each frontal feature reference point (nose root and tip, eye and lip corners, nose wings, lip
midpoints, chin) is, in ``festvis/individualize/mesh_points.toml``, a fixed affine
combination of a few face-mesh points (weights summing to 1, so it moves with the mesh under
any shift, rotation or scaling of the photo): the anatomical vertex of
:data:`festvis.individualize.auto.MESH_VERTEX` plus small weights on its neighbours, and a
depth along the face's forward direction (which shows when the head is turned or tilted:
the outer eye corners of the bundled head lie about 0.15 eye distances behind the mesh's). Why:
MediaPipe's mesh was trained on real faces with its own definitions of, say, a lip corner or
the menton, and the bundled (MakeHuman) head's reference points are particular vertices of
its mesh; the combination learns where that vertex lies relative to the mesh.

The renders are the synthetic persons of :mod:`festvis.individualize.synthetic` with random
smooth deformations (skull, face and mouth width, face height, depth, nose, chin), small
head rotations (yaw, pitch, roll up to 6 degrees), skin tints, key and fill lights and
photo sizes. A TRAINING set fits the weights (ridge regression towards the anatomical
vertex alone, in units of the outer-eye distance); a separate TEST set (other seeds) gives
the figures this script prints, single vertex against fitted combination.

    python scripts/fit_mesh_points.py            # fit, print the test figures, write the file
    python scripts/fit_mesh_points.py --check    # print the figures of the file as it is

It also prints the figures on 40 ARTICULATED test renders (the mouth and jaw in one of the
base model's corpus visemes), which the fit does not train on.

Needs the extra ``festvis[auto]``.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

OUT = Path(__file__).resolve().parents[1] / "festvis" / "individualize" / "mesh_points.toml"
#: Neighbours of the anatomical vertex a combination may use (nearest on the training mean).
NEIGHBOURS = 12
#: Ridge weight per case, in (outer-eye distance)^2 units.
RIDGE = 1e-3
#: Seeds of the articulated test set (mouth and jaw in a corpus viseme; not trained on: a
#: fit on half-articulated renders moved the rest-position lip corners by 2 px and still
#: left the articulated ones 3.5-4 px off, so the fit is on heads at rest, as in photos
#: taken for individualization, and these figures say how far a moving mouth takes it).
ARTICULATED_SEEDS = range(20_000, 20_040)


def random_case(rng: np.random.Generator) -> dict:
    """The parameters of one render: deformation, pose, tint, lights, size."""
    return {
        "ax": rng.uniform(0.92, 1.10), "bx": rng.uniform(-0.006, 0.008),
        "ay": rng.uniform(0.92, 1.05), "by": rng.uniform(-0.001, 0.003),
        "az": rng.uniform(0.95, 1.08), "nose": rng.uniform(-0.15, 0.35),
        "chin": rng.uniform(-0.2, 0.3), "mouth": rng.uniform(-0.06, 0.08),
        "eyes": rng.uniform(-0.04, 0.05),
        "yaw": rng.uniform(-6, 6), "pitch": rng.uniform(-5, 5), "roll": rng.uniform(-5, 5),
        "tint": rng.uniform([0.75, 0.6, 0.5], [1.05, 1.0, 1.0]),
        "key": (rng.uniform(-0.6, 0.6), rng.uniform(-0.7, 0.0), -1.0),
        "key_i": rng.uniform(2.2, 3.8), "fill_i": rng.uniform(0.5, 1.6),
        "ambient": rng.uniform(0.15, 0.4), "size": int(rng.choice([384, 448, 512, 576, 640])),
        # for the articulated test set: one of the base model's corpus visemes, at random
        "viseme": float(rng.uniform()),
    }


def deformation(c: dict):
    """The case's smooth map of points (..., 3) cm, keeping the nose root at the origin."""
    def rot(deg_y: float, deg_x: float, deg_z: float) -> np.ndarray:
        y, x, z = (math.radians(d) for d in (deg_y, deg_x, deg_z))
        ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
        rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
        rz = np.array([[math.cos(z), -math.sin(z), 0], [math.sin(z), math.cos(z), 0], [0, 0, 1]])
        return rz @ rx @ ry

    r = rot(c["yaw"], c["pitch"], c["roll"])

    def f(points):
        p = np.asarray(points, dtype=float)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        front = 1.0 / (1.0 + np.exp(-2.0 * z))
        sx = (c["ax"] + c["bx"] * y + c["mouth"] * np.exp(-((y + 6.5) / 1.5) ** 2)
              + c["eyes"] * np.exp(-(y / 1.5) ** 2))
        zn = (c["az"] * z + c["nose"] * np.exp(-((y + 4.5) / 2.0) ** 2) * front
              + c["chin"] * np.exp(-((y + 10.0) / 2.0) ** 2) / (1.0 + np.exp(-(z + 2.0))))
        q = np.stack([x * sx, y * (c["ay"] + c["by"] * y), zn], axis=-1)
        return q @ r.T

    return f


def render_case(base, c: dict, articulate: bool = False):
    """(mesh points (468, 3) px, true points {name: (2,)} px); ``articulate``: the mouth
    and jaw in the case's viseme, else at rest."""
    from festvis.individualize.facemesh import find_face_mesh
    from festvis.individualize.synthetic import make_synthetic_person
    from festvis.render.scene import Light

    tex = np.clip(np.rint(np.asarray(base.texture, float) * c["tint"]), 0, 255).astype(np.uint8)
    lights = (Light(direction=c["key"], intensity=c["key_i"]),
              Light(direction=(-0.6, -0.1, -1.0), intensity=c["fill_i"]))
    alpha = None
    if articulate:
        alpha = base.viseme_alpha[int(c["viseme"] * len(base.viseme_alpha))]
    person = make_synthetic_person(base, size=(c["size"], c["size"]), noise_px=0.0,
                                   deformation=deformation(c), texture=tex, lights=lights,
                                   ambient=c["ambient"], alpha=alpha)
    mesh = find_face_mesh(person.front)
    truth = person.landmarks.front.points
    return mesh.points, {n: np.asarray(v, float) for n, v in truth.items()}


def collect(base, seeds, articulate: bool = False
            ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Mesh points (N, 468, 3), truth {name: (N, 2)} and scale (N,) of the cases."""
    from festvis.individualize.auto import MESH_VERTEX

    meshes, truths, scales = [], {n: [] for n in MESH_VERTEX}, []
    for s in seeds:
        m, t = render_case(base, random_case(np.random.default_rng(s)), articulate)
        meshes.append(m)
        for n in MESH_VERTEX:
            truths[n].append(t[n])
        scales.append(float(np.hypot(*(m[263, :2] - m[33, :2]))))
    return np.array(meshes), {n: np.array(v) for n, v in truths.items()}, np.array(scales)


def fit(meshes: np.ndarray, truths: dict[str, np.ndarray], scales: np.ndarray) -> dict:
    """{name: MeshPoint}: ridge towards the anatomical vertex alone, weights summing to 1,
    and the depth along the face's forward direction."""
    from festvis.individualize.auto import MESH_VERTEX, MeshPoint, face_forward

    out = {}
    fwd = np.array([face_forward(m) for m in meshes])
    meshes = meshes[:, :, :2]
    norm = (meshes - meshes[:, [33, 263]].mean(1, keepdims=True)) / scales[:, None, None]
    mean = norm.mean(0)
    for name, a in MESH_VERTEX.items():
        t = (truths[name] - meshes[:, [33, 263]].mean(1)) / scales[:, None]
        target = t.mean(0)
        d = np.linalg.norm(mean - target, axis=1)
        d[a] = np.inf
        nb = [int(k) for k in np.argsort(d)[:NEIGHBOURS]]
        # p = m_a + sum_k w_k (m_k - m_a), in normalized units, x and y rows stacked
        # and + depth * forward (the point's offset along the face's forward direction)
        cols = np.stack([(norm[:, k] - norm[:, a]).ravel() for k in nb] + [fwd.ravel()], axis=1)
        rhs = (t - norm[:, a]).ravel()
        lam = RIDGE * len(t)
        w = np.linalg.solve(cols.T @ cols + lam * np.eye(len(nb) + 1), cols.T @ rhs)
        w, depth = w[:-1], float(w[-1])
        weights = [1.0 - float(w.sum())] + [float(v) for v in w]
        out[name] = MeshPoint(tuple([a, *nb]), tuple(weights), depth)
    return out


def errors(meshes: np.ndarray, truths: dict[str, np.ndarray], table: dict, size: np.ndarray
           ) -> dict[str, np.ndarray]:
    """Per point, per case: px distance at 512x512 (scaled from each render's size)."""
    from festvis.individualize.auto import FaceMesh, mesh_reference_points

    out = {n: [] for n in table}
    for m in meshes:
        got = mesh_reference_points(FaceMesh(m, 1.0, 1.0, (0, 0)), table)
        for n in table:
            out[n].append(got[n])
    return {n: np.hypot(*(np.array(v) - truths[n]).T) * 512.0 / size for n, v in out.items()}


def write(table: dict, path: Path, header: str, fitted_for: dict[str, np.ndarray]) -> None:
    lines = [header, "", "# the head's frontal feature points, cm (see "
             "festvis.individualize.auto.table_for)", "[fitted_for]"]
    lines += [f"{n} = [{p[0]:.4f}, {p[1]:.4f}]" for n, p in fitted_for.items()]
    for name, m in table.items():
        lines += ["", f"[{name}]", f"vertices = [{', '.join(str(v) for v in m.vertices)}]",
                  f"weights = [{', '.join(f'{w:.5f}' for w in m.weights)}]",
                  f"depth = {m.depth:.5f}"]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def report(label: str, err: dict[str, np.ndarray]) -> None:
    e = np.concatenate(list(err.values()))
    per_case_med = np.median(np.array(list(err.values())), axis=0)
    print(f"  {label:<22} median {np.median(e):.2f} px, 95% {np.percentile(e, 95):.2f}, "
          f"max {e.max():.2f} ({max(err, key=lambda n: err[n].max())}); "
          f"worst case's median {per_case_med.max():.2f}")


def main() -> None:
    from festvis.individualize.auto import MESH_VERTEX, MeshPoint, mesh_point_table
    from festvis.model import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", type=int, default=160, help="training renders")
    parser.add_argument("--test", type=int, default=80, help="test renders (other seeds)")
    parser.add_argument("--check", action="store_true", help="only evaluate the file")
    args = parser.parse_args()
    base = load_model(None)
    test_seeds = range(10_000, 10_000 + args.test)
    te = collect(base, test_seeds)
    size_te = np.array([random_case(np.random.default_rng(s))["size"] for s in test_seeds])
    single = {n: MeshPoint((k,), (1.0,)) for n, k in MESH_VERTEX.items()}
    if args.check:
        table = mesh_point_table()
    else:
        tr = collect(base, range(args.train))
        table = fit(*tr)
        size_tr = np.array([random_case(np.random.default_rng(s))["size"]
                            for s in range(args.train)])
        print(f"training set ({args.train} renders):")
        report("single vertex", errors(tr[0], tr[1], single, size_tr))
        report("fitted combination", errors(tr[0], tr[1], table, size_tr))
    print(f"test set ({args.test} renders, seeds {test_seeds.start}-{test_seeds.stop - 1}), "
          "px at 512x512:")
    e_single = errors(te[0], te[1], single, size_te)
    e_fit = errors(te[0], te[1], table, size_te)
    report("single vertex", e_single)
    report("fitted combination", e_fit)
    for n in table:
        print(f"    {n:<18} {np.median(e_single[n]):6.2f} -> {np.median(e_fit[n]):5.2f} "
              f"(max {e_single[n].max():5.2f} -> {e_fit[n].max():5.2f})")
    ar = collect(base, ARTICULATED_SEEDS, articulate=True)
    size_ar = np.array([random_case(np.random.default_rng(s))["size"]
                        for s in ARTICULATED_SEEDS])
    print(f"articulated test set ({len(ARTICULATED_SEEDS)} renders, a corpus viseme each, "
          f"seeds {ARTICULATED_SEEDS.start}-{ARTICULATED_SEEDS.stop - 1}):")
    a_single = errors(ar[0], ar[1], single, size_ar)
    a_fit = errors(ar[0], ar[1], table, size_ar)
    report("single vertex", a_single)
    report("fitted combination", a_fit)
    for n in ("lip_corner_left", "lip_corner_right", "lower_lip", "chin"):
        print(f"    {n:<18} {np.median(a_single[n]):6.2f} -> {np.median(a_fit[n]):5.2f} "
              f"(max {a_single[n].max():5.2f} -> {a_fit[n].max():5.2f})")
    if not args.check:
        from festvis.individualize.build import reference_positions
        from festvis.individualize.projections import neutral_points

        _, proj = reference_positions(base, neutral_points(base), "right")
        write(table, OUT, HEADER.format(train=args.train, nb=NEIGHBOURS, ridge=RIDGE),
              {n: proj["front"][n] for n in MESH_VERTEX})
        print(f"wrote {OUT}")


HEADER = """\
# The frontal feature reference points of festvis individualize --auto as fixed affine
# combinations of MediaPipe face-mesh points (weights sum to 1), plus a depth along the face's
# forward direction: point = sum w_k mesh[v_k] + depth * (outer-eye distance) * forward
# (festvis.individualize.auto.MeshPoint).
# The first vertex is the anatomical one (festvis.individualize.auto.MESH_VERTEX).
#
# FITTED, not anatomical: written by scripts/fit_mesh_points.py from {train} training renders of
# the bundled (MakeHuman) head, randomly deformed, posed, tinted and lit; each point has its
# anatomical vertex and its {nb} nearest mesh neighbours and a depth, ridge {ridge} (outer-eye
# distance units) towards the anatomical vertex alone. The script prints the figures on separate
# test renders.
# Do not edit by hand: re-run the script (it is deterministic for a given renderer)."""


if __name__ == "__main__":
    main()
