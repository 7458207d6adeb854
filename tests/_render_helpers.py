"""Shared test scenes for the renderer tests: a textured sphere and mask helpers."""

from __future__ import annotations

import numpy as np

RADIUS = 8.0


def sphere_uv(v: np.ndarray) -> np.ndarray:
    """Equirectangular uv: u from the angle about y (u = 0.5 at +z), v = 1 at the top."""
    u = 0.5 + np.arctan2(v[:, 0], v[:, 2]) / (2 * np.pi)
    w = 0.5 + np.arcsin(np.clip(v[:, 1] / RADIUS, -1, 1)) / np.pi
    return np.stack([u, w], axis=1)


def sphere_texture() -> np.ndarray:
    """Top half red, bottom half blue, a green band on the +x side (u = 0.75)."""
    tex = np.zeros((64, 128, 3), np.uint8)
    tex[:32] = (210, 40, 40)
    tex[32:] = (40, 40, 210)
    tex[:, 88:104] = (40, 210, 40)  # u in 0.69 .. 0.81, around +x
    return tex


def silhouette(frame: np.ndarray, background) -> np.ndarray:
    bg = np.round(np.asarray(background) * 255).astype(int)
    return np.any(np.abs(frame.astype(int) - bg) > 2, axis=2)
