"""Compiled ray casting against a gridded heightmap (Z-down world, bilinear cells)."""

from __future__ import annotations

import numba as nb
import numpy as np

from rockcat.synth.raycast import ray_rock


@nb.njit(cache=True, inline="always")
def sample(hm, x0, y0, cell, x, y):
    """Bilinear height (m, up positive) of the grid at world (x, y); outside: edge value."""
    fx = (x - x0) / cell
    fy = (y - y0) / cell
    nx, ny = hm.shape[1], hm.shape[0]
    if fx < 0:
        fx = 0.0
    if fy < 0:
        fy = 0.0
    if fx > nx - 1.001:
        fx = nx - 1.001
    if fy > ny - 1.001:
        fy = ny - 1.001
    ix = int(fx)
    iy = int(fy)
    tx = fx - ix
    ty = fy - iy
    return (hm[iy, ix] * (1 - tx) + hm[iy, ix + 1] * tx) * (1 - ty) + (hm[iy + 1, ix] * (1 - tx) + hm[iy + 1, ix + 1] * tx) * ty


@nb.njit(parallel=True, cache=True)
def cast(origin, dirs, hm, x0, y0, cell, max_slope, t_max):
    """Return the hit distance of each ray on the heightmap (inf: none within t_max)."""
    n = dirs.shape[0]
    out = np.full(n, np.inf)
    for i in nb.prange(n):
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        rate = abs(dz) + max_slope * np.sqrt(dx * dx + dy * dy)
        t = 0.05
        prev = 0.0
        for _ in range(6000):
            z = origin[2] + t * dz
            clear = -sample(hm, x0, y0, cell, origin[0] + t * dx, origin[1] + t * dy) - z
            if clear <= 0:
                lo, hi = prev, t
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    if -sample(hm, x0, y0, cell, origin[0] + mid * dx, origin[1] + mid * dy) - (origin[2] + mid * dz) <= 0:
                        hi = mid
                    else:
                        lo = mid
                out[i] = hi
                break
            prev = t
            t += max(clear / rate * 0.8, 0.001)
            if t > t_max:
                break
    return out


@nb.njit(cache=True)
def cast_solids(origin, dirs, centres, axes, rots, facets, nfs, hm, x0, y0, cell, depth, ids, which):
    """Depth-test every ray against every solid (few rays, few solids); buried entry
    points do not count. Returns per-solid counts of rays that would hit it alone."""
    full = np.zeros(centres.shape[0], np.int64)
    for i in range(dirs.shape[0]):
        for r in range(centres.shape[0]):
            t0, t1, wh = ray_rock(origin, dirs[i], centres[r], axes[r], rots[r], facets[r], nfs[r])
            if wh == -2 or t1 <= 0:
                continue
            t = max(t0, 1e-6)
            x = origin[0] + t * dirs[i, 0]
            y = origin[1] + t * dirs[i, 1]
            z = origin[2] + t * dirs[i, 2]
            if z > -sample(hm, x0, y0, cell, x, y):
                continue
            full[r] += 1
            if t < depth[i]:
                depth[i] = t
                ids[i] = r + 1
                which[i] = wh
    return full
