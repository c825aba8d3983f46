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


def add_cobbles(hm: np.ndarray, x0: float, y0: float, cell: float, rng: np.random.Generator, count: int,
                x_span: tuple[float, float], y_span: tuple[float, float],
                radius_span: tuple[float, float]) -> np.ndarray:
    """Return the Z-down heights ``hm`` (grid at ``x0``, ``y0`` of ``cell`` m) with up to
    ``count`` cobbles on them: domes of radius drawn in ``radius_span`` (m), 0.6 of it
    tall, centred in ``x_span`` x ``y_span``, each lying on the face ``hm`` beneath it
    (one layer, as the heap renderer lays them: a cobble follows the slope under it and
    stands on no other, for a stack of cobbles on a face at its angle of repose rolls
    off); a centre where the face is under 2 cm (off the pile) gets none. Until
    2026-12-24 each dome stood level at its centre's height with earlier cobbles
    included, so that on a 38-degree face cobbles of 0.3 m at most stacked into towers
    up to 1 m tall with ledges of 0.6 m: lumps no geometry tells from boulders."""
    face = np.asarray(hm, dtype=float)
    out = face.copy()
    gx, gy = np.meshgrid(x0 + cell * np.arange(hm.shape[1]), y0 + cell * np.arange(hm.shape[0]))
    for _ in range(count):
        cx, cy = rng.uniform(*x_span), rng.uniform(*y_span)
        cr = rng.uniform(*radius_span)
        base = float(sample(face, x0, y0, cell, cx, cy)) if cx > x0 and cy > y0 else 0.0
        if base <= 0.02:
            continue
        d2 = ((gx - cx) ** 2 + (gy - cy) ** 2) / cr**2
        out = np.maximum(out, np.where(d2 < 1, face + cr * 0.6 * np.sqrt(np.clip(1 - d2, 0, None)), 0))
    return out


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
