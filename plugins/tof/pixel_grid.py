"""The pixel grid of an organized frame: the angle between neighbouring rays, the range image."""

from __future__ import annotations

import numpy as np


def range_image(xyz: np.ndarray, raw: np.ndarray, width: int, height: int) -> np.ndarray:
    """Return the (height, width) range image (m) of the points ``xyz`` at row-major
    pixel indices ``raw``; NaN where the frame has no return."""
    img = np.full(width * height, np.nan)
    img[raw] = np.linalg.norm(xyz, axis=1)
    return img.reshape(height, width)


def pixel_pitch_rad(xyz: np.ndarray, raw: np.ndarray, width: int, height: int) -> float:
    """Return the angle between the rays of neighbouring pixels (radians; the median over
    horizontally and vertically adjacent pairs of an organized frame), 0 for an
    unorganized one (no pixel grid to measure)."""
    if height <= 1 or len(raw) < 2:
        return 0.0
    pos = np.full(width * height, -1, np.int64)
    pos[raw] = np.arange(len(raw))
    rays = xyz / np.maximum(np.linalg.norm(xyz, axis=1, keepdims=True), 1e-12)
    grid = pos.reshape(height, width)
    angles = []
    for a, b in ((grid[:, :-1], grid[:, 1:]), (grid[:-1, :], grid[1:, :])):
        ok = (a >= 0) & (b >= 0)
        dots = np.einsum("ij,ij->i", rays[a[ok]], rays[b[ok]])
        angles.append(np.arccos(np.clip(dots, -1.0, 1.0)))
    both = np.concatenate(angles)
    return float(np.median(both)) if both.size else 0.0
