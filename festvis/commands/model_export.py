"""``festvis model export``: write a viseme's render mesh as OBJ, PLY or glTF (GLB) via trimesh."""

from __future__ import annotations

import argparse

NAME = ("model", "export")
HELP = "export the head at a viseme as a 3D mesh (.obj, .ply, .glb) with its texture"

FORMATS = (".obj", ".ply", ".glb")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add MODEL, --viseme, --points, -o."""
    parser.add_argument("model", nargs="?", default=None, metavar="MODEL",
                        help="model file (default: the bundled generic head)")
    parser.add_argument("--viseme", default="_", metavar="V",
                        help="corpus viseme (default: the rest position _)")
    parser.add_argument("--points", action="store_true",
                        help="export the model points as a point cloud instead of the mesh")
    parser.add_argument("-o", "--output", required=True, metavar="FILE",
                        help="output file: .obj (with .mtl and texture .png beside it), .ply or "
                             ".glb")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing .mtl or .png beside an .obj (default: refuse)")


def export_mesh(model, label: str, output: str, *, points_only: bool = False,
                force: bool = False) -> None:
    """Write viseme ``label`` of ``model`` to ``output`` (format from the extension).

    An .obj's companions (``STEM.mtl``, ``STEM.png``) that already exist are replaced
    only with ``force`` (an OutputError otherwise, before anything is written).
    """
    from pathlib import Path

    import numpy as np
    import trimesh
    from PIL import Image

    from ..errors import UsageError
    from ..fileio import atomic_path, check_companion

    out = Path(output)
    ext = out.suffix.lower()
    if ext not in FORMATS:
        raise UsageError(f"cannot export to {out.name!r}: use one of {', '.join(FORMATS)}")
    alpha = model.alpha_of(label)
    if points_only:
        geom = trimesh.PointCloud(model.points(alpha))
    else:
        verts = model.render_vertices(alpha)
        visual = trimesh.visual.TextureVisuals(
            uv=np.asarray(model.uv), image=Image.fromarray(np.asarray(model.texture)))
        visual.material.name = out.stem  # the OBJ's texture becomes <stem>.png
        geom = trimesh.Trimesh(vertices=verts, faces=np.asarray(model.faces), visual=visual,
                               process=False)
    if ext == ".obj" and not points_only:
        # OBJ has companions (material and texture); write them all, then rename into place
        from trimesh.exchange.obj import export_obj

        text, files = export_obj(geom, include_texture=True, return_texture=True,
                                 mtl_name=out.stem + ".mtl")
        for name in files:
            check_companion(out.with_name(name), out, force)
        for name, data in files.items():
            with atomic_path(out.with_name(name)) as tmp:
                tmp.write_bytes(data)
        with atomic_path(out) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return
    data = geom.export(file_type=ext[1:])
    with atomic_path(out) as tmp:
        tmp.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))


def run(args: argparse.Namespace) -> int:
    """Export the mesh."""
    from ..model import load_model

    model = load_model(args.model)
    export_mesh(model, args.viseme, args.output, points_only=args.points, force=args.force)
    if not args.quiet:
        print(f"wrote {args.output} (viseme {args.viseme})")
    return 0
