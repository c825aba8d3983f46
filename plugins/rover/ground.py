"""Local ground planes Z = A X + B Y + C fitted to XYZ points (Di et al. eq. 3-4).

Frames are Z-down (MER rover and site frames): a point *under* the ground has a
larger Z than the plane at its (X, Y); a rock's points lie *above* it (smaller Z).
"""

from __future__ import annotations

import numpy as np


def fit_ground(xyz: np.ndarray, refits: int = 3, min_points: int = 10) -> np.ndarray | None:
    """Fit Z = A X + B Y + C to points (n, 3) in metres, then refit ``refits`` times on
    the points under the plane only. Returns (A, B, C) or None if too few points."""
    pts = xyz[np.isfinite(xyz).all(axis=1)]
    if len(pts) < min_points:
        return None
    use = pts
    coef = None
    for _ in range(refits + 1):
        if len(use) < 3:
            break
        sol = _lsq_plane(use)
        if sol is None:
            break
        coef = sol
        below = pts[:, 2] >= pts[:, 0] * sol[0] + pts[:, 1] * sol[1] + sol[2]  # Z down: under the plane
        if below.sum() < min_points:
            break
        use = pts[below]
    return coef


def _lsq_plane(pts: np.ndarray) -> np.ndarray | None:
    """Least squares Z = A X + B Y + C by the 3 x 3 normal equations, centred for
    conditioning. Plain NumPy reductions: the result does not depend on BLAS threads."""
    x, y, z = pts[:, 0].astype(np.float64), pts[:, 1].astype(np.float64), pts[:, 2].astype(np.float64)
    mx, my, mz = x.mean(), y.mean(), z.mean()
    dx, dy, dz = x - mx, y - my, z - mz
    sxx, sxy, syy = float(np.dot(dx, dx)), float(np.dot(dx, dy)), float(np.dot(dy, dy))
    sxz, syz = float(np.dot(dx, dz)), float(np.dot(dy, dz))
    det = sxx * syy - sxy * sxy
    if det <= 1e-12 * max(sxx * syy, 1e-300):
        return None
    a = (sxz * syy - syz * sxy) / det
    b = (syz * sxx - sxz * sxy) / det
    return np.array([a, b, mz - a * mx - b * my])


def recentre(coef: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """Return the plane moved along Z so that the median height of ``xyz`` above it is
    zero. The refits under the plane keep rocks out of its orientation but sink it to
    the lower envelope of the ground (about two noise levels low); the median of a
    rectangle where rocks are a minority is the ground itself."""
    h = height_above(xyz.reshape(-1, 3), coef)
    h = h[np.isfinite(h)]
    if h.size == 0:
        return coef
    a, b, c = coef
    return np.array([a, b, c - float(np.median(h)) * np.sqrt(a * a + b * b + 1.0)])


def height_above(xyz: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """Return each point's perpendicular distance above the plane (m; NaN for NaN points).

    Positive means above the ground (toward smaller Z in a Z-down frame).
    """
    a, b, c = coef
    return (a * xyz[..., 0] + b * xyz[..., 1] + c - xyz[..., 2]) / np.sqrt(a * a + b * b + 1.0)


def ground_noise(heights: np.ndarray) -> float:
    """Return a robust noise level (m) of ground heights: 1.4826 x the median absolute
    deviation from the median of the points' heights above the fitted plane. Rocks
    cover a minority of a twice-expanded rectangle, so they barely move it."""
    h = heights[np.isfinite(heights)]
    if h.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(h - np.median(h))))


def expanded_rect(sl: tuple[slice, slice], shape: tuple[int, int], factor: float = 2.0) -> tuple[slice, slice]:
    """Return the bounding rectangle ``sl`` grown to ``factor`` times its size, centred."""
    out = []
    for s, n in zip(sl, shape):
        size = s.stop - s.start
        grow = int(np.ceil(size * (factor - 1) / 2.0))
        out.append(slice(max(s.start - grow, 0), min(s.stop + grow, n)))
    return out[0], out[1]
