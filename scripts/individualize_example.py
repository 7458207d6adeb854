"""The synthetic individualization example: figures, and the README's pictures.

    python scripts/individualize_example.py [--model BASE] [--work DIR] [--docs docs/]

Makes a synthetic person (the generic head under a known smooth deformation,
rendered from the front and from the right with 1 px marking noise: see
festvis.individualize.synthetic), individualizes the base head from it in several
ways, and prints the RMS error of the recovered 3D points (neutral shape and all
visemes) against the truth and against the baseline (the base head scaled to the
landmarks), how much the DFFD insertion order matters, and the run times. With
``--docs`` it also writes the pictures the README shows.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def rms_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))) * 10.0)


def errors(new, person) -> tuple[float, float]:
    rest = new.points(new.alpha_of("_"))
    return rms_mm(rest, person.neutral), rms_mm(new.points(new.viseme_alpha), person.visemes)


def main() -> None:
    from festvis.individualize.build import Options, individualize, reference_positions
    from festvis.individualize.dffd import order_sensitivity
    from festvis.individualize.landmarks import to_model_units
    from festvis.individualize.projections import VIEWS, neutral_points, project
    from festvis.individualize.synthetic import make_synthetic_person, write_synthetic_person
    from festvis.model import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="base model (default: the generic head)")
    parser.add_argument("--work", default="individualize_example",
                        help="directory for the photos, landmarks and models")
    parser.add_argument("--docs", default=None, help="write the README pictures here")
    args = parser.parse_args()
    work = Path(args.work)
    base = load_model(args.model)
    neutral = neutral_points(base)

    t0 = time.perf_counter()
    person = make_synthetic_person(base, noise_px=1.0, seed=0)
    paths = write_synthetic_person(person, work)
    print(f"synthetic person: {paths['front']}, {paths['profile']}, {paths['landmarks']} "
          f"({time.perf_counter() - t0:.1f} s)")
    print(f"model: {base.n_points} points, {base.n_vertices} render vertices, "
          f"{len(base.viseme_labels)} visemes")

    _, base_proj = reference_positions(base, neutral, "right")
    scaled = to_model_units(person.landmarks, base_proj["front"], base_proj["profile"])
    num = sum(float(np.dot(b, scaled.front[n])) for n, b in base_proj["front"].items())
    num += sum(float(np.dot(b, scaled.profile[n])) for n, b in base_proj["profile"].items())
    den = sum(float(np.dot(b, b)) for v in VIEWS for b in base_proj[v].values())
    factor = num / den
    print(f"baseline (base head scaled x{factor:.4f} to the landmarks): neutral "
          f"{rms_mm(factor * neutral, person.neutral):.2f} mm, all visemes "
          f"{rms_mm(factor * base.points(base.viseme_alpha), person.visemes):.2f} mm RMS")
    print(f"no change at all (the base head): neutral {rms_mm(neutral, person.neutral):.2f} mm")

    print("\nRMS error of the individualized head, mm (neutral / all visemes), run time:")
    runs = [("incremental, index order (default)", Options()),
            ("incremental, nearest first", Options(order="nearest")),
            ("incremental, farthest first", Options(order="farthest")),
            ("direct (references only)", Options(method="direct")),
            ("incremental, displacement transfer", Options(transfer="displacement")),
            ("direct, displacement transfer", Options(method="direct", transfer="displacement"))]
    models = {}
    for label, opts in runs:
        t = time.perf_counter()
        result = individualize(base, person.landmarks, person.front, person.profile, opts)
        dt = time.perf_counter() - t
        e_n, e_v = errors(result.model, person)
        models[label] = result
        print(f"  {label:<38} {e_n:5.2f} / {e_v:5.2f}   {dt:5.1f} s")

    print("\nmarking noise and scale (incremental, index order):")
    for noise, known in ((0.0, True), (3.0, True), (1.0, False)):
        p = make_synthetic_person(base, noise_px=noise, seed=1, known_distance=known)
        r = individualize(base, p.landmarks, p.front, p.profile, Options())
        e_n, e_v = errors(r.model, p)
        how = "known eye-corner distance" if known else "scale from the base model"
        print(f"  noise {noise:.0f} px, {how:<26} {e_n:5.2f} / {e_v:5.2f}")

    print("\nDoes the insertion order matter? (incremental DFFD of the model points, 3 fixed "
          "and 5 random orders)")
    for view in VIEWS:
        names = list(base_proj[view])
        src = np.array([base_proj[view][n] for n in names])
        dst = np.array([(scaled.front if view == "front" else scaled.profile)[n] for n in names])
        s = order_sensitivity(src, dst, project(neutral, view), n_orders=5)
        shift = np.sqrt(np.mean(np.sum((dst - src) ** 2, axis=1))) * 10
        print(f"  {view:<8} between orders: max {s['max_between_orders_cm'] * 10:.3f} mm, RMS "
              f"{s['rms_between_orders_cm'] * 10:.3f} mm; incremental vs direct: max "
              f"{s['max_vs_direct_cm'] * 10:.3f} mm, RMS {s['rms_vs_direct_cm'] * 10:.3f} mm "
              f"(reference displacements: {shift:.1f} mm RMS)")

    if args.docs:
        t = time.perf_counter()
        cyl = individualize(base, person.landmarks, person.front, person.profile,
                            Options(texture="cylindrical"))
        print(f"\ncylindrical texture: {time.perf_counter() - t:.1f} s")
        from festvis.individualize.synthetic import target_model
        from festvis.render.animate import RenderOptions, render_still

        opts = RenderOptions(view="profile", size=(240, 320), fov_y=2.0)
        photo = render_still(target_model(base, person), None, opts).astype(float)
        head = np.any(np.abs(photo - photo[0, 0]) > 10, axis=-1)
        for label, result in (("frontal", models[runs[0][0]]), ("cylindrical", cyl)):
            img = render_still(result.model, None, opts).astype(float)
            diff = np.abs(img - photo).mean(axis=-1)[head]
            print(f"  {label} texture, rendered in profile against the person: "
                  f"{(diff > 30).mean() * 100:.1f} % of the head's pixels off by more than 30 "
                  f"grey levels (mean difference {diff.mean():.1f})")
        pictures(Path(args.docs), base, person, models[runs[0][0]], cyl)


def pictures(docs: Path, base, person, frontal, cylindrical) -> None:
    """The README's pictures (small PNGs)."""
    from PIL import Image, ImageDraw

    from festvis.render.animate import RenderOptions, render_still

    docs.mkdir(parents=True, exist_ok=True)

    def small(img: np.ndarray, w: int = 240) -> Image.Image:
        im = Image.fromarray(img)
        return im.resize((w, round(im.height * w / im.width)), Image.Resampling.LANCZOS)

    # 1. the photos with the marked points
    tiles = []
    for view, photo in (("front", person.front), ("profile", person.profile)):
        im = Image.fromarray(photo).convert("RGB")
        d = ImageDraw.Draw(im)
        for x, y in person.landmarks.view(view).points.values():
            d.ellipse([x - 4, y - 4, x + 4, y + 4], outline=(200, 30, 30), width=2)
        tiles.append(small(np.asarray(im)))
    strip(tiles).save(docs / "individualize_photos.png", optimize=True)

    # 2. renders: base, frontal texture, cylindrical texture, from the front and the side
    tiles = []
    for view in ("front", "profile"):
        opts = RenderOptions(view=view, size=(240, 300), fov_y=12.0)
        for model in (base, frontal.model, cylindrical.model):
            tiles.append(Image.fromarray(render_still(model, None, opts)))
        tiles.append(Image.fromarray(render_still(cylindrical.model,
                                                  cylindrical.model.alpha_of("a:"), opts)))
    grid = Image.new("RGB", (240 * 4, 300 * 2), "white")
    for k, tile in enumerate(tiles):
        grid.paste(tile, ((k % 4) * 240, (k // 4) * 300))
    grid.save(docs / "individualize_renders.png", optimize=True)

    # 3. the cylindrical texture
    small(cylindrical.model.texture, 320).save(docs / "individualize_texture.png",
                                               optimize=True)
    print(f"wrote {docs}/individualize_photos.png, individualize_renders.png, "
          "individualize_texture.png")


def strip(tiles):
    from PIL import Image

    w = sum(t.width for t in tiles)
    h = max(t.height for t in tiles)
    out = Image.new("RGB", (w, h), "white")
    x = 0
    for t in tiles:
        out.paste(t, (x, 0))
        x += t.width
    return out


if __name__ == "__main__":
    main()
