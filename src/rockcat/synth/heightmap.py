"""Compiled ray casting against a gridded heightmap (Z-down world, bilinear cells)."""

from __future__ import annotations

import numba as nb
import numpy as np

from rockcat.synth.raycast import hit_solid, march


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


@nb.njit(cache=True)
def _grid_height(x, y, args):
    return sample(args[0], args[1], args[2], args[3], x, y)


def cast(origin, dirs, hm, x0, y0, cell, max_slope, t_max):
    """Return the hit distance of each ray on the heightmap (inf: none within t_max)."""
    return march(origin, dirs, _grid_height, (hm, float(x0), float(y0), float(cell)), max_slope, t_max, 6000, 0.001, 0.0)


def cast_solids(origin, dirs, centres, axes, rots, facets, nfs, hm, x0, y0, cell, depth, ids, which):
    """Depth-test every ray against every solid (few rays, few solids); buried entry
    points do not count. Returns per-solid counts of rays that would hit it alone."""
    return _cast_solids(origin, dirs, centres, axes, rots, facets, nfs, _grid_height,
                        (hm, float(x0), float(y0), float(cell)), depth, ids, which)


@nb.njit  # not cached: takes a jitted function (raycast docstring)
def _cast_solids(origin, dirs, centres, axes, rots, facets, nfs, height, args, depth, ids, which):
    full = np.zeros(centres.shape[0], np.int64)
    for i in range(dirs.shape[0]):
        for r in range(centres.shape[0]):
            t, wh = hit_solid(origin, dirs[i], centres[r], axes[r], rots[r], facets[r], nfs[r], height, args)
            if wh == -2:
                continue
            full[r] += 1
            if t < depth[i]:
                depth[i] = t
                ids[i] = r + 1
                which[i] = wh
    return full
