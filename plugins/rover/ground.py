"""Local ground planes Z = A X + B Y + C fitted to XYZ points (Di et al. eq. 3-4).

Frames are Z-down (MER rover and site frames): a point *under* the ground has a
larger Z than the plane at its (X, Y); a rock's points lie *above* it (smaller Z).
"""

from __future__ import annotations

import numba as nb
import numpy as np


def fit_ground(xyz: np.ndarray, refits: int = 3, min_points: int = 10) -> np.ndarray | None:
    """Fit Z = A X + B Y + C to points (n, 3) in metres, then refit ``refits`` times on
    the points under the plane only. Returns (A, B, C) or None if too few points."""
    pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    ok, a, b, c = _fit_ground(pts[:, 0].copy(), pts[:, 1].copy(), pts[:, 2].copy(), int(refits), int(min_points))
    return np.array([a, b, c]) if ok else None


@nb.njit(cache=True)
def _fit_ground(x, y, z, refits, min_points):
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    px = x[keep]
    py = y[keep]
    pz = z[keep]
    n = px.size
    if n < min_points:
        return False, 0.0, 0.0, 0.0
    ok, a, b, c = plane_lsq(px, py, pz, n)
    if not ok:
        return False, 0.0, 0.0, 0.0
    a, b, c = refit_under(px, py, pz, n, a, b, c, refits, min_points, np.empty(n), np.empty(n), np.empty(n))
    return True, a, b, c


@nb.njit(cache=True)
def refit_under(px, py, pz, m, a, b, c, refits, min_points, qx, qy, qz):
    """Refit Z = A X + B Y + C ``refits`` times on the first ``m`` points that lie under
    the current plane (Z down: larger Z), stopping when fewer than ``min_points``
    remain; ``qx, qy, qz`` are scratch buffers of length >= m. Returns (A, B, C)."""
    for _ in range(refits):
        q = 0
        for k in range(m):
            if pz[k] >= a * px[k] + b * py[k] + c:
                qx[q] = px[k]
                qy[q] = py[k]
                qz[q] = pz[k]
                q += 1
        if q < max(min_points, 3):
            break
        ok, a2, b2, c2 = plane_lsq(qx, qy, qz, q)
        if not ok:
            break
        a, b, c = a2, b2, c2
    return a, b, c


@nb.njit(cache=True)
def plane_lsq(px, py, pz, m):
    """Least squares Z = A X + B Y + C over the first ``m`` points by the centred 3 x 3
    normal equations; returns (ok, A, B, C). Serial sums: results do not depend on
    thread counts."""
    mx = 0.0
    my = 0.0
    mz = 0.0
    for k in range(m):
        mx += px[k]
        my += py[k]
        mz += pz[k]
    mx /= m
    my /= m
    mz /= m
    sxx = 0.0
    sxy = 0.0
    syy = 0.0
    sxz = 0.0
    syz = 0.0
    for k in range(m):
        dx = px[k] - mx
        dy = py[k] - my
        dz = pz[k] - mz
        sxx += dx * dx
        sxy += dx * dy
        syy += dy * dy
        sxz += dx * dz
        syz += dy * dz
    det = sxx * syy - sxy * sxy
    if det <= 1e-12 * max(sxx * syy, 1e-300):
        return False, 0.0, 0.0, 0.0
    a = (sxz * syy - syz * sxy) / det
    b = (syz * sxx - sxz * sxy) / det
    return True, a, b, mz - a * mx - b * my


def recentre(coef: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """Return the plane moved along Z so that the median height of ``xyz`` above it is
    zero. The refits under the plane keep rocks out of its orientation but sink it to
    the lower envelope of the ground (about two noise levels low); the median of a
    rectangle where rocks are a minority is the ground itself."""
    return recentred_heights(xyz, coef)[0]


def height_above(xyz: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """Return each point's perpendicular distance above the plane (m; NaN for NaN points).

    Positive means above the ground (toward smaller Z in a Z-down frame).
    """
    a, b, c = coef
    return (a * xyz[..., 0] + b * xyz[..., 1] + c - xyz[..., 2]) / np.sqrt(a * a + b * b + 1.0)


def recentred_heights(xyz: np.ndarray, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``recentre`` and ``height_above`` in one compiled pass: return the plane moved
    to the points' median height, each point's height above it (m, shape of ``xyz``
    without its last axis, NaN kept) and the ground noise (m): 1.4826 x the median
    absolute deviation of those heights (rocks cover a minority of a twice-expanded
    rectangle, so they barely move it)."""
    pts = np.ascontiguousarray(xyz, dtype=np.float64).reshape(-1, 3)
    a, b, c = (float(v) for v in coef)
    h, c2, sigma = _recentred(pts, a, b, c)
    return np.array([a, b, c2]), h.reshape(xyz.shape[:-1]), sigma


@nb.njit(cache=True)
def _recentred(pts, a, b, c):
    n = pts.shape[0]
    norm = np.sqrt(a * a + b * b + 1.0)
    h = np.empty(n)
    vals = np.empty(n)
    m = 0
    for i in range(n):
        h[i] = (a * pts[i, 0] + b * pts[i, 1] + c - pts[i, 2]) / norm
        if np.isfinite(h[i]):
            vals[m] = h[i]
            m += 1
    if m == 0:
        return h, c, 0.0
    med = np.median(vals[:m])
    for i in range(n):
        h[i] -= med
    for k in range(m):
        vals[k] = abs(vals[k] - med)
    return h, c - med * norm, 1.4826 * np.median(vals[:m])


def expanded_rect(sl: tuple[slice, slice], shape: tuple[int, int], factor: float = 2.0) -> tuple[slice, slice]:
    """Return the bounding rectangle ``sl`` grown to ``factor`` times its size, centred."""
    out = []
    for s, n in zip(sl, shape):
        size = s.stop - s.start
        grow = int(np.ceil(size * (factor - 1) / 2.0))
        out.append(slice(max(s.start - grow, 0), min(s.stop + grow, n)))
    return out[0], out[1]
