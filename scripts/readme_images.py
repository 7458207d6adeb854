"""Make every image the README shows, and check the committed ones against them.

    python scripts/readme_images.py --check            # CI: exit 1 when an image drifted
    python scripts/readme_images.py --write            # regenerate docs/*.png in place
    python scripts/readme_images.py --out DIR          # write them to DIR only

The one place that knows how each README image is made. It reads the README for every
``docs/*.png`` (``![...](docs/x.png)`` and the ``-o docs/x.png`` of a command the README
quotes) and refuses to run when one has no recipe here, so a new picture cannot be added
without its generator. The recipes run the README's own commands and scripts:

- ``docs/head_front.png``, ``docs/head_profile.png``, ``docs/head_three-quarter.png``: the
  ``festvis model show ... -o docs/head_VIEW.png`` commands quoted in the README, run as
  written (read from the README, so the two cannot drift apart);
- ``individualize_photos.png``, ``individualize_renders.png``:
  ``scripts/individualize_example.py --docs``;
- ``individualize_reference_points.png``: ``scripts/individualize_diagram.py``;
- ``individualize_annotate.png``: ``scripts/individualize_annotate_screenshot.py`` on the
  example's photos (headless Chromium);
- ``individualize_auto_astronaut.png``, ``individualize_auto_neutralize.png``:
  ``scripts/individualize_auto.py --docs`` (needs ``festvis[auto]``).

Tolerance (``--check``): a fresh image matches the committed one when both have the same
size and, over all pixels and channels, the mean absolute difference is at most
:data:`MEAN_TOL` (of 255) and at most :data:`SHARE_TOL` of the pixels differ by more than
:data:`PIXEL_TOL` in any channel. Renders are deterministic on one machine; the tolerance
absorbs another CPU's rasterizer rounding and font hinting in the Chromium screenshot, not
a change of what the picture shows.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"

#: Mean absolute difference allowed, in levels of 255.
MEAN_TOL = 2.0
#: A pixel "differs" when a channel differs by more than this many levels ...
PIXEL_TOL = 48
#: ... and at most this share of the pixels may differ.
SHARE_TOL = 0.01

#: Image -> the recipe that makes it (a key of RECIPES).
IMAGES = {
    "head_front.png": "model_show",
    "head_profile.png": "model_show",
    "head_three-quarter.png": "model_show",
    "individualize_photos.png": "example",
    "individualize_renders.png": "example",
    "individualize_reference_points.png": "diagram",
    "individualize_annotate.png": "annotate",
    "individualize_auto_astronaut.png": "auto",
    "individualize_auto_neutralize.png": "auto",
}


def readme_images(text: str) -> list[str]:
    """The ``docs/*.png`` names the README shows or writes, in order, without duplicates."""
    names = re.findall(r"\(docs/([A-Za-z0-9_.-]+\.png)\)|-o docs/([A-Za-z0-9_.-]+\.png)", text)
    seen: list[str] = []
    for shown, written in names:
        name = shown or written
        if name not in seen:
            seen.append(name)
    return seen


def model_show_commands(text: str) -> dict[str, list[str]]:
    """The README's ``festvis model show ... -o docs/NAME.png`` commands, as words, by NAME."""
    found = {}
    for m in re.finditer(r"`(festvis model show [^`]*-o docs/([A-Za-z0-9_.-]+\.png)[^`]*)`",
                         text):
        found[m.group(2)] = shlex.split(m.group(1))
    if not found:
        raise SystemExit("README: no `festvis model show ... -o docs/NAME.png` command")
    return found


def _run(cmd: list[str]) -> None:
    print("+ " + " ".join(shlex.quote(c) for c in cmd), file=sys.stderr)
    subprocess.run(cmd, cwd=REPO, check=True)


def make_all(out: Path, wanted: set[str]) -> None:
    """Run the recipes of the ``wanted`` images, writing into ``out``."""
    py = sys.executable
    text = README.read_text(encoding="utf-8")
    recipes = {IMAGES[name] for name in wanted}
    work = out / "_work"
    if "model_show" in recipes:
        commands = model_show_commands(text)
        for name in sorted(n for n in wanted if IMAGES[n] == "model_show"):
            if name not in commands:
                raise SystemExit(f"README: no `festvis model show ... -o docs/{name}` command")
            words = [str(out / name) if w == f"docs/{name}" else w for w in commands[name]]
            _run([py, "-m", "festvis", "-q", *words[1:]])
    if "example" in recipes or "annotate" in recipes:
        _run([py, "scripts/individualize_example.py", "--work", str(work), "--docs", str(out)])
    if "diagram" in recipes:
        _run([py, "scripts/individualize_diagram.py", "-o",
              str(out / "individualize_reference_points.png")])
    if "annotate" in recipes:
        _run([py, "scripts/individualize_annotate_screenshot.py", str(work / "front.png"),
              str(work / "profile.png"), str(work / "landmarks.json"), "-o",
              str(out / "individualize_annotate.png")])
    if "auto" in recipes:
        _run([py, "scripts/individualize_auto.py", "--docs", str(out)])


def difference(a: np.ndarray, b: np.ndarray) -> tuple[float, float] | None:
    """(mean absolute difference, share of differing pixels), or None for another size."""
    if a.shape != b.shape:
        return None
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return float(d.mean()), float((d.max(axis=-1) > PIXEL_TOL).mean())


def _load(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true",
                      help="make the images in a scratch folder and compare them with docs/")
    mode.add_argument("--write", action="store_true", help="regenerate docs/*.png in place")
    mode.add_argument("--out", metavar="DIR", help="write the images to DIR only")
    parser.add_argument("--only", nargs="+", metavar="NAME",
                        help="just these images (names in docs/)")
    args = parser.parse_args(argv)
    names = readme_images(README.read_text(encoding="utf-8"))
    unknown = [n for n in names if n not in IMAGES]
    if unknown:
        print(f"README shows {', '.join(unknown)} but {Path(__file__).name} has no recipe "
              f"for it: add it to IMAGES", file=sys.stderr)
        return 2
    wanted = set(args.only or names)
    if wanted - set(names):
        print(f"not a README image: {', '.join(sorted(wanted - set(names)))}", file=sys.stderr)
        return 2
    docs = REPO / "docs"
    with tempfile.TemporaryDirectory(prefix="festvis-readme-") as tmp:
        fresh_dir = Path(tmp)
        make_all(fresh_dir, wanted)
        target = docs if args.write else Path(args.out) if args.out else None
        drifted = []
        for name in sorted(wanted):
            fresh = fresh_dir / name
            if not fresh.is_file():
                print(f"{name}: its recipe wrote no file", file=sys.stderr)
                return 1
            if target is not None:
                target.mkdir(parents=True, exist_ok=True)
                (target / name).write_bytes(fresh.read_bytes())
                print(f"wrote {target / name}")
                continue
            committed = docs / name
            diff = None if not committed.is_file() else difference(_load(committed),
                                                                    _load(fresh))
            if diff is None:
                drifted.append(f"{name}: missing or another size")
                continue
            mean, share = diff
            ok = mean <= MEAN_TOL and share <= SHARE_TOL
            print(f"{name}: mean |diff| {mean:.2f}/255, {share:.2%} of pixels differ by more "
                  f"than {PIXEL_TOL} -> {'ok' if ok else 'DRIFTED'}")
            if not ok:
                drifted.append(name)
        if drifted:
            print("README images drifted (python scripts/readme_images.py --write, then look "
                  "at them): " + "; ".join(drifted), file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
