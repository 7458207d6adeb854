"""Automatic landmarks (``--auto``): accuracy figures and the README picture.

Prints

1. how far the automatic frontal reference points lie from the true ones on renders of
   the bundled head at 512x512 (its own neutral head, and the synthetic person of
   :mod:`festvis.individualize.synthetic`), in pixels: median, maximum, per point; and
   on the neutral head through wider lenses (8-25 degrees) than the synthetic photos' 2;
   (the fitted feature points' figures on their own test renders:
   ``scripts/fit_mesh_points.py --check``)
2. the RMS error (mm) of the synthetic person's individualized head against its known
   3D shape, with the hand-marked landmarks (1 px noise) beside the automatic ones
   (frontal and profile photo; frontal photo alone);
3. with ``--docs DIR``: ``individualize_auto_astronaut.png``, the scikit-image astronaut
   photo beside front and three-quarter renders of the head made from it with
   ``--auto``, speaking /a:/, /u:/ and /ama/.

Needs the extra ``festvis[auto]`` (and scikit-image for 3).

    python scripts/individualize_auto.py --docs docs/
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def rms_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))) * 10.0)


def frontal_errors(base, person) -> dict[str, float]:
    """Pixel distance of each automatic frontal point from the true (noise-free) one."""
    from festvis.individualize.auto import auto_landmarks

    found = auto_landmarks(base, person.front, neutralize=True)
    out = {}
    for name, (x, y) in person.landmarks.front.points.items():
        p = found.landmarks.front.points[name]
        out[name] = float(np.hypot(p[0] - x, p[1] - y))
    return out


def main() -> None:
    from festvis.individualize.auto import MESH_VERTEX, individualize_auto
    from festvis.individualize.build import individualize
    from festvis.individualize.synthetic import make_synthetic_person
    from festvis.model import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="base model (default: the generic head)")
    parser.add_argument("--docs", default=None, help="write the README picture here")
    args = parser.parse_args()
    base = load_model(args.model)
    print(f"base head: {base.metadata.get('path') or 'bundled generic head'} "
          f"({base.n_points} points, {base.n_vertices} render vertices)")

    # 1. frontal points on renders at 512x512 (true positions: the projected references)
    cases = {
        "bundled head (neutral)": make_synthetic_person(
            base, size=(512, 512), noise_px=0.0, deformation=lambda p: np.asarray(p, float),
            texture=base.texture),
        "synthetic person": make_synthetic_person(base, size=(512, 512), noise_px=0.0),
    }
    print("\nautomatic frontal points vs the true ones, px at 512x512:")
    per_point = {}
    for label, person in cases.items():
        err = frontal_errors(base, person)
        per_point[label] = err
        e = np.array(list(err.values()))
        print(f"  {label:<24} median {np.median(e):.2f}, max {e.max():.2f} "
              f"({max(err, key=err.get)}), RMS {np.sqrt(np.mean(e ** 2)):.2f}, n {len(e)}")
    names = list(next(iter(per_point.values())))
    print("  per point:  " + "  ".join(f"{label}" for label in per_point))
    for n in names:
        print(f"    {n:<18}" + "".join(f"{per_point[lab][n]:8.2f}" for lab in per_point))

    # the same head through wider lenses (closer cameras) than the synthetic photos' 2 degrees
    print("\nthe bundled head through wider lenses (all points; the 13 feature points):")
    for fov in (8.0, 15.0, 25.0):
        wide = make_synthetic_person(base, size=(512, 512), noise_px=0.0, fov_y=fov,
                                     deformation=lambda p: np.asarray(p, float),
                                     texture=base.texture)
        err = frontal_errors(base, wide)
        e = np.array(list(err.values()))
        f = np.array([err[n] for n in MESH_VERTEX])
        print(f"  field of view {fov:4.1f} deg: median {np.median(e):.2f}, max {e.max():.2f} "
              f"({max(err, key=err.get)}); features median {np.median(f):.2f}, "
              f"max {f.max():.2f}")

    # 2. the synthetic person: hand-marked vs automatic landmarks
    person = make_synthetic_person(base, noise_px=1.0, seed=0)

    def errs(model) -> str:
        rest = model.points(model.alpha_of("_"))
        return (f"neutral {rms_mm(rest, person.neutral):.2f} mm, all visemes "
                f"{rms_mm(model.points(model.viseme_alpha), person.visemes):.2f} mm")

    print("\nsynthetic person (640x480 photos), RMS error against the known 3D head:")
    hand = individualize(base, person.landmarks, person.front, person.profile)
    print(f"  hand-marked landmarks (1 px noise), both photos: {errs(hand.model)}")
    import dataclasses

    no_kd = dataclasses.replace(person.landmarks, known_distance=None)
    hand_nokd = individualize(base, no_kd, person.front, person.profile)
    print(f"  the same without the known distance:             {errs(hand_nokd.model)}")
    auto2, found2 = individualize_auto(base, person.front, person.profile)
    print(f"  --auto, frontal and profile photo:               {errs(auto2.model)}")
    auto1, _ = individualize_auto(base, person.front, None)
    print(f"  --auto, frontal photo only:                      {errs(auto1.model)}")
    kd = person.landmarks.known_distance
    auto2k, _ = individualize_auto(base, person.front, person.profile, known_distance=kd)
    print(f"  --auto and the known distance, both photos:      {errs(auto2k.model)}")
    auto1k, _ = individualize_auto(base, person.front, None, known_distance=kd)
    print(f"  --auto and the known distance, frontal only:     {errs(auto1k.model)}")
    print(f"  the base head unchanged:                         {errs(base)}")
    prof = found2.landmarks.profile.points
    e = [np.hypot(*np.subtract(prof[n], person.landmarks.profile.points[n])) for n in prof]
    print(f"  automatic profile points vs hand-marked: median {np.median(e):.2f} px, "
          f"max {max(e):.2f} px")

    if args.docs:
        pictures(Path(args.docs), base)


def pictures(docs: Path, base) -> None:
    """The astronaut photo beside front and three-quarter renders of its head speaking."""
    from PIL import Image, ImageDraw
    from skimage import data

    from festvis.individualize.auto import individualize_auto
    from festvis.render.animate import RenderOptions, render_still

    docs.mkdir(parents=True, exist_ok=True)
    photo = data.astronaut()
    result, found = individualize_auto(base, photo, None, source="skimage.data.astronaut()")
    model = result.model
    tile = 200
    crop = Image.fromarray(photo).crop((120, 10, 330, 250)).resize((tile, round(tile * 240 / 210)),
                                                                   Image.Resampling.LANCZOS)
    rows = []
    for view in ("front", "three-quarter"):
        opts = RenderOptions(view=view, size=(tile, crop.height), fov_y=12.0, framing="face")
        rows.append([Image.fromarray(render_still(model, model.alpha_of(v), opts))
                     for v in ("a:", "u:", "ama")])
    h = crop.height
    label_h = 18
    grid = Image.new("RGB", (tile * 4, (h + label_h) * 2), "white")
    d = ImageDraw.Draw(grid)
    grid.paste(crop, (0, label_h))
    d.text((4, 2), "photo (skimage astronaut)", fill=(0, 0, 0))
    for r, (view, tiles) in enumerate(zip(("front", "three-quarter"), rows, strict=True)):
        for c, (v, t) in enumerate(zip(("/a:/", "/u:/", "/ama/"), tiles, strict=True)):
            x, y = tile * (c + 1), r * (h + label_h)
            grid.paste(t, (x, y + label_h))
            d.text((x + 4, y + 2), f"{v} {view}", fill=(0, 0, 0))
    out = docs / "individualize_auto_astronaut.png"
    grid.save(out, optimize=True)
    print(f"\nwrote {out}")
    # the mouth at rest and at /ama/, neutralized (default) and not (--no-neutralize)
    kept, _ = individualize_auto(base, photo, None, neutralize=False)
    opts = RenderOptions(view="front", size=(240, 160), fov_y=12.0, framing="mouth")
    mouth = Image.new("RGB", (240 * 2, (160 + label_h) * 2), "white")
    d = ImageDraw.Draw(mouth)
    for r, (label, m) in enumerate((("neutralized", model), ("--no-neutralize", kept.model))):
        for c, v in enumerate(("_", "ama")):
            x, y = 240 * c, r * (160 + label_h)
            mouth.paste(Image.fromarray(render_still(m, m.alpha_of(v), opts)), (x, y + label_h))
            d.text((x + 4, y + 2), f"{'rest' if v == '_' else '/ama/'}, {label}", fill=(0, 0, 0))
    out = docs / "individualize_auto_neutralize.png"
    mouth.save(out, optimize=True)
    print(f"wrote {out}")
    for note in found.notes:
        print(f"  note: {note}")


if __name__ == "__main__":
    main()
