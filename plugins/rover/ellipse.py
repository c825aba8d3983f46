"""Direct least-squares ellipse fit (Fitzgibbon, Pilu & Fisher 1999) in the numerically
stable form of Halir & Flusser (1998), and the angularity and circularity of Di et al.

Angularity (Di et al. eq. 5-7) is the RMS of the conic residual
F(x, y) = a x^2 + b xy + c y^2 + d x + e y + f over the boundary points, with the conic
scaled so that b^2 - 4ac = -1. The residual of a conic depends on the coordinate
scale, so the boundary is first normalised: centred on its mean and divided by its
RMS distance from it. A perfect ellipse gives 0 whatever its size; a square ~0.05.
Circularity (eq. 8) is the eccentricity sqrt(1 - b^2/a^2) of the fitted ellipse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ellipse:
    """A fitted ellipse in the input coordinates (x = column, y = row, pixels)."""

    x0: float
    y0: float
    a: float  # semi-major axis
    b: float  # semi-minor axis
    theta_deg: float  # major axis angle from +x toward +y
    angularity: float
    eccentricity: float


def fit_conic(x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Return conic coefficients (a, b, c, d, e, f) of the best ellipse, or None."""
    d1 = np.column_stack([x * x, x * y, y * y])
    d2 = np.column_stack([x, y, np.ones_like(x)])
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    try:
        t = -np.linalg.solve(s3, s2.T)
    except np.linalg.LinAlgError:
        return None
    m = s1 + s2 @ t
    m = np.array([m[2] / 2, -m[1], m[0] / 2])
    try:
        w, v = np.linalg.eig(m)
    except np.linalg.LinAlgError:
        return None
    v = np.real(v)
    cond = 4 * v[0] * v[2] - v[1] ** 2
    ok = np.flatnonzero(cond > 0)
    if ok.size == 0:
        return None
    a1 = v[:, ok[0]]
    return np.concatenate([a1, t @ a1])


def fit_ellipse(x: np.ndarray, y: np.ndarray) -> Ellipse | None:
    """Fit an ellipse to boundary points (pixels); None for fewer than 6 points or a
    degenerate fit."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.size < 6:
        return None
    mx, my = x.mean(), y.mean()
    s = np.sqrt(np.mean((x - mx) ** 2 + (y - my) ** 2))
    if not np.isfinite(s) or s == 0:
        return None
    xn, yn = (x - mx) / s, (y - my) / s
    conic = fit_conic(xn, yn)
    if conic is None:
        return None
    a, b, c, d, e, f = conic
    disc = b * b - 4 * a * c
    if disc >= 0:
        return None
    k = 1.0 / np.sqrt(-disc)  # scale so that b^2 - 4ac = -1
    resid = (a * xn * xn + b * xn * yn + c * yn * yn + d * xn + e * yn + f) * k
    angularity = float(np.sqrt(np.mean(resid * resid)))
    # geometric parameters in normalised coordinates
    x0 = (2 * c * d - b * e) / disc
    y0 = (2 * a * e - b * d) / disc
    lam = np.linalg.eigvalsh(np.array([[a, b / 2], [b / 2, c]]))
    fc = a * x0 * x0 + b * x0 * y0 + c * y0 * y0 + d * x0 + e * y0 + f
    if fc == 0 or np.any(lam == 0):
        return None
    axes2 = -fc / lam
    if np.any(axes2 <= 0):
        return None
    major, minor = np.sqrt(axes2.max()), np.sqrt(axes2.min())
    # major axis direction: eigenvector of the smaller |lambda|
    wv, vv = np.linalg.eigh(np.array([[a, b / 2], [b / 2, c]]))
    i = int(np.argmin(np.abs(wv)))
    theta = float(np.degrees(np.arctan2(vv[1, i], vv[0, i])))
    theta = (theta + 90.0) % 180.0 - 90.0
    ecc = float(np.sqrt(max(0.0, 1.0 - (minor / major) ** 2)))
    return Ellipse(x0 * s + mx, y0 * s + my, major * s, minor * s, theta, angularity, ecc)
