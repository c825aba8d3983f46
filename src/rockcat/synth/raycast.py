"""Compiled ray casting of a heightfield terrain with convex rocks (Z-down frames).

Terrain: ``Z = -h(x, y)`` with ``h`` a sum of sinusoids plus a tilt (metres). Rocks:
ellipsoids (semi-axes ``ax``, rotation ``rot`` local->world) optionally clipped by
half-spaces ``n . p_local <= d`` (angular rocks). Everything is analytic, so the
truth is exact.

The functions that take a jitted height function as an argument (``march``,
``hit_solid``, ``_cast_rocks``, ``heightmap._cast_solids``) are compiled per process,
not cached: numba keys a cache entry by the dispatcher argument's identity, which
differs in every process, so each run missed the cache, appended an entry, and the
index eventually failed to save ("ReferenceError: underlying object has vanished",
numba issue 2956) — seen here after 18 entries.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def terrain_h(x, y, waves):
    """Height above datum (m, up positive) at (x, y); waves rows: (A, kx, ky, phase)."""
    h = 0.0
    for k in range(waves.shape[0]):
        h += waves[k, 0] * np.sin(waves[k, 1] * x + waves[k, 2] * y + waves[k, 3])
    return h


@nb.njit(cache=True, inline="always")
def terrain_grad(x, y, waves):
    gx = 0.0
    gy = 0.0
    for k in range(waves.shape[0]):
        c = waves[k, 0] * np.cos(waves[k, 1] * x + waves[k, 2] * y + waves[k, 3])
        gx += c * waves[k, 1]
        gy += c * waves[k, 2]
    return gx, gy


@nb.njit(cache=True)
def _hash(ix, iy, seed):
    h = (ix * 374761393 + iy * 668265263 + seed * 2147483647) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFF) / 65535.0


@nb.njit(cache=True)
def value_noise(x, y, cell, seed):
    """Smooth value noise in [0, 1] with cell size ``cell`` (m)."""
    fx = x / cell
    fy = y / cell
    ix = int(np.floor(fx))
    iy = int(np.floor(fy))
    tx = fx - ix
    ty = fy - iy
    tx = tx * tx * (3 - 2 * tx)
    ty = ty * ty * (3 - 2 * ty)
    a = _hash(ix, iy, seed)
    b = _hash(ix + 1, iy, seed)
    c = _hash(ix, iy + 1, seed)
    d = _hash(ix + 1, iy + 1, seed)
    return (a * (1 - tx) + b * tx) * (1 - ty) + (c * (1 - tx) + d * tx) * ty


@nb.njit(cache=True)
def ray_rock(o, d, centre, ax, rot, facets, nf):
    """Return (t_entry, t_exit, which) of a ray against a rock; which = -1 ellipsoid,
    k >= 0 facet k, -2 miss."""
    # to local (unscaled)
    lo = np.empty(3)
    ld = np.empty(3)
    for i in range(3):
        lo[i] = rot[0, i] * (o[0] - centre[0]) + rot[1, i] * (o[1] - centre[1]) + rot[2, i] * (o[2] - centre[2])
        ld[i] = rot[0, i] * d[0] + rot[1, i] * d[1] + rot[2, i] * d[2]
    qa = 0.0
    qb = 0.0
    qc = -1.0
    for i in range(3):
        so = lo[i] / ax[i]
        sd = ld[i] / ax[i]
        qa += sd * sd
        qb += 2 * so * sd
        qc += so * so
    disc = qb * qb - 4 * qa * qc
    if disc <= 0:
        return np.inf, -np.inf, -2
    sq = np.sqrt(disc)
    t0 = (-qb - sq) / (2 * qa)
    t1 = (-qb + sq) / (2 * qa)
    which = -1
    for k in range(nf):
        nd = facets[k, 0] * ld[0] + facets[k, 1] * ld[1] + facets[k, 2] * ld[2]
        no = facets[k, 0] * lo[0] + facets[k, 1] * lo[1] + facets[k, 2] * lo[2]
        if abs(nd) < 1e-12:
            if no > facets[k, 3]:
                return np.inf, -np.inf, -2
            continue
        t = (facets[k, 3] - no) / nd
        if nd < 0:
            if t > t0:
                t0 = t
                which = k
        else:
            if t < t1:
                t1 = t
    if t0 >= t1:
        return np.inf, -np.inf, -2
    return t0, t1, which


@nb.njit(cache=True)
def rock_normal(p, centre, ax, rot, facets, which):
    n = np.empty(3)
    if which >= 0:
        for i in range(3):
            n[i] = rot[i, 0] * facets[which, 0] + rot[i, 1] * facets[which, 1] + rot[i, 2] * facets[which, 2]
    else:
        lp = np.empty(3)
        for i in range(3):
            lp[i] = (rot[0, i] * (p[0] - centre[0]) + rot[1, i] * (p[1] - centre[1]) + rot[2, i] * (p[2] - centre[2])) / (ax[i] * ax[i])
        for i in range(3):
            n[i] = rot[i, 0] * lp[0] + rot[i, 1] * lp[1] + rot[i, 2] * lp[2]
    s = np.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
    return n / s


@nb.njit(parallel=True)  # not cached: takes a jitted function (raycast docstring)
def march(origin, dirs, height, args, max_slope, t_max, max_iter, min_step, step_growth):
    """Return the hit distance of each ray on the surface Z = -height(x, y, args)
    (inf: none within ``t_max``): sphere tracing with the surface's Lipschitz bound
    ``max_slope`` (steps of at least ``min_step + step_growth * t``), refined by
    bisection. ``height`` is any compiled function of (x, y, args)."""
    n = dirs.shape[0]
    out = np.full(n, np.inf)
    for i in nb.prange(n):
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        rate = abs(dz) + max_slope * np.sqrt(dx * dx + dy * dy)
        t = 0.05
        prev = 0.0
        for _ in range(max_iter):
            clear = -height(origin[0] + t * dx, origin[1] + t * dy, args) - (origin[2] + t * dz)  # > 0: above
            if clear <= 0:
                lo, hi = prev, t
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    if -height(origin[0] + mid * dx, origin[1] + mid * dy, args) - (origin[2] + mid * dz) <= 0:
                        hi = mid
                    else:
                        lo = mid
                out[i] = hi
                break
            prev = t
            t += max(clear / rate * 0.8, min_step + step_growth * t)
            if t > t_max:
                break
    return out


@nb.njit(cache=True)
def _waves_height(x, y, args):
    return terrain_h(x, y, args[0])


def cast_terrain(origin, dirs, waves, max_slope, t_max):
    """Return hit distance per ray on the sinusoid terrain (inf = no hit within ``t_max``)."""
    return march(origin, dirs, _waves_height, (waves,), max_slope, t_max, 4000, 0.002, 0.0005)


@nb.njit  # not cached: takes a jitted function (raycast docstring)
def hit_solid(origin, d, centre, ax, rot, facets, nf, height, args):
    """Return (t, which) of a ray entering a solid above the surface Z = -height(x, y,
    args); (inf, -2) for a miss or an entry point buried under the ground."""
    t0, t1, wh = ray_rock(origin, d, centre, ax, rot, facets, nf)
    if wh == -2 or t1 <= 0:
        return np.inf, -2
    t = max(t0, 1e-6)
    if origin[2] + t * d[2] > -height(origin[0] + t * d[0], origin[1] + t * d[1], args):
        return np.inf, -2  # entry point buried: the ground is in front
    return t, wh


def cast_rocks(origin, dirs, shape, boxes, centres, axes, rots, facets, nfs, waves, depth, ids, which_out):
    """Depth-test every rock over its projected pixel box; update depth/ids in place.
    Returns per-rock counts of pixels the rock would cover alone (above ground)."""
    return _cast_rocks(origin, dirs, shape, boxes, centres, axes, rots, facets, nfs, _waves_height, (waves,),
                       depth, ids, which_out)


@nb.njit  # not cached: takes a jitted function (raycast docstring)
def _cast_rocks(origin, dirs, shape, boxes, centres, axes, rots, facets, nfs, height, args, depth, ids, which_out):
    h, w = shape
    full = np.zeros(centres.shape[0], np.int64)
    for r in range(centres.shape[0]):
        r0, r1, c0, c1 = boxes[r, 0], boxes[r, 1], boxes[r, 2], boxes[r, 3]
        for row in range(max(r0, 0), min(r1, h)):
            for col in range(max(c0, 0), min(c1, w)):
                i = row * w + col
                t, wh = hit_solid(origin, dirs[i], centres[r], axes[r], rots[r], facets[r], nfs[r], height, args)
                if wh == -2:
                    continue
                full[r] += 1
                if t < depth[i]:
                    depth[i] = t
                    ids[i] = r + 1
                    which_out[i] = wh
    return full


@nb.njit(parallel=True, cache=True)
def shade(origin, dirs, depth, ids, which, centres, axes, rots, facets, nfs, radii, waves, sun,
          albedo_rock, soil_seed, ambient):
    """Return per-pixel radiance factor (albedo x illumination), -1 for sky."""
    n = dirs.shape[0]
    out = np.empty(n)
    for i in nb.prange(n):
        t = depth[i]
        if not np.isfinite(t):
            out[i] = -1.0
            continue
        p = np.empty(3)
        for k in range(3):
            p[k] = origin[k] + t * dirs[i, k]
        rid = ids[i] - 1
        if rid >= 0:
            nrm = rock_normal(p, centres[rid], axes[rid], rots[rid], facets[rid], which[i])
            tex = value_noise(p[0] * 3.1 + rid * 7.0, p[1] * 3.1 + p[2] * 5.0, 0.05, soil_seed + 17)
            alb = albedo_rock[rid] * (0.85 + 0.3 * tex)
        else:
            gx, gy = terrain_grad(p[0], p[1], waves)
            nrm = np.array([gx, gy, -1.0])  # up normal of Z = -h
            nrm /= np.sqrt(gx * gx + gy * gy + 1.0)
            tex = (0.5 * value_noise(p[0], p[1], 0.6, soil_seed) + 0.3 * value_noise(p[0], p[1], 0.12, soil_seed + 1)
                   + 0.2 * value_noise(p[0], p[1], 0.03, soil_seed + 2))
            alb = 0.7 + 0.6 * tex
        cosi = nrm[0] * sun[0] + nrm[1] * sun[1] + nrm[2] * sun[2]
        lit = 0.0
        if cosi > 0:
            lit = 1.0
            q = np.empty(3)
            for k in range(3):
                q[k] = p[k] + 1e-3 * nrm[k]
            for r in range(centres.shape[0]):
                if r == rid:
                    continue
                # quick reject: distance from the rock centre to the shadow ray
                v0 = centres[r, 0] - q[0]
                v1 = centres[r, 1] - q[1]
                v2 = centres[r, 2] - q[2]
                s = v0 * sun[0] + v1 * sun[1] + v2 * sun[2]
                if s < -radii[r]:
                    continue
                d2 = v0 * v0 + v1 * v1 + v2 * v2 - s * s
                if d2 > radii[r] * radii[r]:
                    continue
                t0, t1, wh = ray_rock(q, sun, centres[r], axes[r], rots[r], facets[r], nfs[r])
                if wh != -2 and t1 > 0:
                    lit = 0.0
                    break
        out[i] = alb * (ambient + (1 - ambient) * lit * max(cosi, 0.0))
    return out
