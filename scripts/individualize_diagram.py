"""Draw the reference points of ``festvis individualize`` on a model's projections.

    python scripts/individualize_diagram.py [--model BASE] [-o PNG]

Left: the frontal projection (x, y) of the neutralized model; right: its profile
projection (z, y) as a photo of the speaker's right side shows it (face to the
right). Grey dots are the model points, labelled dots the reference points; the
edge (outline) points are drawn as squares.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def draw(model, out: Path, side: str = "right") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from festvis.fileio import atomic_path
    from festvis.individualize.projections import neutral_points, project
    from festvis.individualize.reference import load_reference_points, points_for, resolve

    neutral = neutral_points(model)
    anchors = resolve(model, neutral)
    mesh = model.render_from_points(neutral)
    refs = load_reference_points()
    fig, all_axes = plt.subplots(1, 3, figsize=(13, 7.0), dpi=80,
                                 gridspec_kw={"width_ratios": [1, 1, 0.62]})
    axes, legend = all_axes[:2], all_axes[2]
    numbers = {p.name: k for k, p in enumerate(refs, start=1)}
    for ax, view in zip(axes, ("front", "profile"), strict=True):
        proj = project(neutral, view)
        flip = -1.0 if (view == "profile" and side == "left") else 1.0
        outline = project(mesh, view)
        ax.scatter(flip * outline[:, 0], outline[:, 1], s=1, c="#e1e3e8", lw=0)
        ax.scatter(flip * proj[:, 0], proj[:, 1], s=4, c="#8a909c", lw=0)
        for p in points_for(view, side, refs):
            x, y = project(anchors[p.name].position, view)
            ax.scatter([flip * x], [y], s=42 if p.edge else 30, marker="s" if p.edge else "o",
                       c="#c0392b" if p.edge else "#1f4e79", zorder=3)
            ax.annotate(str(numbers[p.name]), (flip * x, y), xytext=(4, 2),
                        textcoords="offset points", fontsize=8, color="#111", weight="bold")
        ax.set_aspect("equal")
        ax.set_title({"front": "frontal projection (x, y)",
                      "profile": f"{side} profile projection (z, y)"}[view])
        ax.set_xlabel("cm")
        ax.grid(alpha=0.25)
    axes[0].set_ylabel("cm (origin: nose root)")
    legend.axis("off")
    lines = []
    for p in refs:
        where = "+".join("F" if v == "front" else ("P-" + p.side if p.side else "P")
                         for v in p.views)
        lines.append(f"{numbers[p.name]:>2}  {p.name}  [{where}]")
    legend.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", family="monospace",
                fontsize=8.5, transform=legend.transAxes)
    legend.set_title("F: front, P: profile photo", fontsize=9)
    fig.suptitle("festvis individualize: reference points (circles: features, squares: edge "
                 "points)", fontsize=11)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
    return out


def main() -> None:
    from festvis.model import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="base model (default: generic head)")
    parser.add_argument("--side", choices=("left", "right"), default="right")
    parser.add_argument("-o", "--output", default="docs/individualize_reference_points.png")
    args = parser.parse_args()
    path = draw(load_model(args.model), Path(args.output), args.side)
    print(f"wrote {path}")
    print(f"model points: {np.asarray(load_model(args.model).mean).shape[0]}")


if __name__ == "__main__":
    main()
