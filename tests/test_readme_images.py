"""The README's images have one generator (scripts/readme_images.py, run by CI)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("readme_images", REPO / "scripts/readme_images.py")
readme_images = importlib.util.module_from_spec(spec)
spec.loader.exec_module(readme_images)


def test_every_image_the_readme_shows_has_a_recipe_and_exists():
    names = readme_images.readme_images((REPO / "README.md").read_text(encoding="utf-8"))
    views = {"head_front.png", "head_profile.png", "head_three-quarter.png"}
    assert views <= set(names) and len(names) >= 9
    assert set(names) <= set(readme_images.IMAGES)
    assert all((REPO / "docs" / n).is_file() for n in names)


def test_the_head_pictures_are_made_by_the_readmes_own_commands():
    """Front, profile and three-quarter, each at rest, /a:/, /u:/, /ama/, /afa/, /ala/."""
    commands = readme_images.model_show_commands(
        (REPO / "README.md").read_text(encoding="utf-8"))
    for view in ("front", "profile", "three-quarter"):
        words = commands[f"head_{view}.png"]
        assert words[:3] == ["festvis", "model", "show"] and f"docs/head_{view}.png" in words
        assert words[words.index("--view") + 1] == view
        visemes = words[words.index("--viseme") + 1:]
        assert visemes[:6] == ["_", "a:", "u:", "ama", "afa", "ala"]


def test_the_tolerance_passes_rounding_and_fails_a_changed_picture():
    rng = np.random.default_rng(0)
    a = rng.integers(0, 256, (120, 160, 3)).astype(np.uint8)
    noisy = np.clip(a.astype(int) + rng.integers(-2, 3, a.shape), 0, 255).astype(np.uint8)
    mean, share = readme_images.difference(a, noisy)
    assert mean <= readme_images.MEAN_TOL and share <= readme_images.SHARE_TOL
    changed = a.copy()
    changed[30:60, 40:80] = 255 - changed[30:60, 40:80]        # a mouth that moved
    mean, share = readme_images.difference(a, changed)
    assert share > readme_images.SHARE_TOL
    assert readme_images.difference(a, a[:100]) is None
