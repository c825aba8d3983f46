"""A second synthetic TOF pile, built another way: a muck pile deposited fragment by fragment.

``tof.render_frame`` draws a smooth heap with cobbles and analytic boulders ray-cast on
top. This renderer shares only the sensor model with it, so that the boulder pipeline
can be checked on a pile it was not tuned on. The pile is a heap of fines covered by
fragments (convex hulls of random points on an ellipsoid) whose sizes follow a power law
from 0.08 m to 0.4 m, with a few oversize boulders (0.4-1.2 m) among them. Each fragment
is dropped onto the current surface (a 1 cm heightfield, Z up) and settles until a
random share of its underside touches or cuts into it; fragments seek the hollows, so
boulders are partly buried by the ones after them. Fines then fill the gaps between
fragments to a little below their crests. The fragments' hull triangles and the fines'
surface are z-buffered into the sensor's image (exact ray-plane range per pixel), so
every fragment is its own truth instance and the undersides of rocks are what they are.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull

from rockcat.synth.tof import (FOV_DEG, HEIGHT, SENSOR_DISTANCE_M, WIDTH, TofFrame, _sensor, exposed_dims, focal,
                               pixel_rays)

CELL_M = 0.01  # deposition grid
FINES_CELL = 2  # the fines' surface is drawn on every second deposition cell
EXTENT_M = 3.5  # the grid spans +-EXTENT_M around the heap's axis; flat ground beyond
FRAGMENT_SIZES_M = (0.08, 0.4)
FRAGMENT_EXPONENT = 2.5  # number density of fragment sizes ~ d^-exponent
BOULDER_SIZES_M = (0.4, 1.2)
FINES_WINDOW_M = 0.55  # the fines' surface: a low percentile of the pile's over this window, ...
FINES_SMOOTH_M = 0.15  # ... smoothed by a Gaussian of this sigma ...
FINES_BELOW_M = (0.08, 0.2)  # ... and lowered by this much


def _hull(rng: np.random.Generator, d: float, smooth: bool = False) -> ConvexHull:
    """Return a convex fragment of size ``d`` (m) in its local frame (Z up, centred): the
    hull of random points on an ellipsoid, randomly turned (a mound: smooth and low)."""
    a = d / 2
    ax = np.array([a, a * rng.uniform(0.6, 1.0), a * (0.55 if smooth else rng.uniform(0.4, 0.8))])
    k = 300 if smooth else int(rng.integers(10, 25))
    p = rng.normal(size=(k, 3))
    p = p / np.linalg.norm(p, axis=1, keepdims=True) * ax
    yaw, tilt = rng.uniform(0, 2 * np.pi), rng.uniform(0, 0.5)
    cz, sz = np.cos(yaw), np.sin(yaw)
    ct, st = np.cos(tilt), np.sin(tilt)
    turn = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]])
    return ConvexHull(p @ turn.T)


def _column(eq: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the bottom and top (m, relative to the fragment's centre) of the hull with
    half-spaces ``eq`` (n.x + c <= 0) along vertical lines at offsets (dx, dy) (m); NaN
    where a line misses it."""
    rhs = -(eq[:, 3] + np.outer(dx, eq[:, 0]) + np.outer(dy, eq[:, 1]))  # nz * z <= rhs
    nz = eq[:, 2]
    up, down, flat = nz > 1e-9, nz < -1e-9, np.abs(nz) <= 1e-9
    top = np.min(rhs[:, up] / nz[up], axis=1)
    bot = np.max(rhs[:, down] / nz[down], axis=1)
    ok = (top > bot) & np.all(rhs[:, flat] >= 0, axis=1)
    return np.where(ok, bot, np.nan), np.where(ok, top, np.nan)


def _concavity(top: np.ndarray, i: float, j: float, radius_cells: float) -> float:
    """Height (m) of the surface at cell (i, j) above the mean of a ring around it: < 0 in a hollow."""
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    ri = np.clip((i + radius_cells * np.sin(ang)).astype(int), 0, top.shape[0] - 1)
    rj = np.clip((j + radius_cells * np.cos(ang)).astype(int), 0, top.shape[1] - 1)
    return float(top[int(i), int(j)] - top[ri, rj].mean())


def _deposit(top: np.ndarray, hull: ConvexHull, centre_xy: np.ndarray, rest_quantile: float) -> float | None:
    """Drop ``hull`` at ``centre_xy`` (m) onto ``top`` (Z up, m) until the share
    ``rest_quantile`` of its underside touches or cuts into the surface (1: it rests on its
    highest contact; less: it settles into the fines and between its neighbours), and
    raise ``top`` under it. Returns the height of its centre (m), or None off the grid."""
    eq = hull.equations
    n = top.shape[0]
    r = int(np.ceil(np.max(np.abs(hull.points)) / CELL_M)) + 2
    ci, cj = (centre_xy[1] + EXTENT_M) / CELL_M, (centre_xy[0] + EXTENT_M) / CELL_M
    i0, i1, j0, j1 = int(ci) - r, int(ci) + r + 1, int(cj) - r, int(cj) + r + 1
    if i0 < 0 or j0 < 0 or i1 > n or j1 > n:
        return None
    ii, jj = np.mgrid[i0:i1, j0:j1]
    bot, up = _column(eq, jj.ravel() * CELL_M - EXTENT_M - centre_xy[0], ii.ravel() * CELL_M - EXTENT_M - centre_xy[1])
    inside = np.isfinite(bot)
    if not inside.any():
        return None
    sub = top[i0:i1, j0:j1].ravel()
    z = float(np.quantile(sub[inside] - bot[inside], rest_quantile))
    top[i0:i1, j0:j1] = np.maximum(sub, np.where(inside, z + up, -np.inf)).reshape(ii.shape)
    return z


@nb.njit(cache=True)
def _raster(verts, tris, tri_id, width, height, fx, fy, rng_out, id_out, cos_out):
    """Z-buffer triangles (vertices in sensor metres: x right, y down, z forward) into the
    image: per pixel the range (m) along its ray to the nearest triangle, that triangle's
    id and the cosine of incidence."""
    cxp, cyp = (width - 1) / 2.0, (height - 1) / 2.0
    u = np.empty(3)
    v = np.empty(3)
    for m in range(tris.shape[0]):
        a, b, c = verts[tris[m, 0]], verts[tris[m, 1]], verts[tris[m, 2]]
        if a[2] < 0.1 or b[2] < 0.1 or c[2] < 0.1:
            continue
        for k, p in enumerate((a, b, c)):
            u[k] = fx * p[0] / p[2] + cxp
            v[k] = fy * p[1] / p[2] + cyp
        c0, c1 = max(int(np.ceil(u.min())), 0), min(int(np.floor(u.max())), width - 1)
        r0, r1 = max(int(np.ceil(v.min())), 0), min(int(np.floor(v.max())), height - 1)
        if c0 > c1 or r0 > r1:
            continue
        e1 = b - a
        e2 = c - a
        nrm = np.array([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]])
        nn = np.sqrt(np.sum(nrm * nrm))
        den = (v[1] - v[2]) * (u[0] - u[2]) + (u[2] - u[1]) * (v[0] - v[2])
        if nn == 0 or den == 0:
            continue
        nrm /= nn
        for r in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                l0 = ((v[1] - v[2]) * (col - u[2]) + (u[2] - u[1]) * (r - v[2])) / den
                l1 = ((v[2] - v[0]) * (col - u[2]) + (u[0] - u[2]) * (r - v[2])) / den
                if l0 < -1e-9 or l1 < -1e-9 or l0 + l1 > 1 + 1e-9:
                    continue
                d = np.array([(col - cxp) / fx, (r - cyp) / fy, 1.0])
                dn = np.sum(nrm * d)
                if dn == 0:
                    continue
                dl = np.sqrt(np.sum(d * d))
                rr = np.sum(nrm * a) / dn * dl
                if 0 < rr < rng_out[r, col]:
                    rng_out[r, col] = rr
                    id_out[r, col] = tri_id[m]
                    cos_out[r, col] = abs(dn) / dl


def _grid_triangles(z_up: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the world vertices (Z down, m) and triangles of the heightfield ``z_up`` sampled every ``step`` cells."""
    h = z_up[::step, ::step]
    g = np.arange(h.shape[0]) * CELL_M * step - EXTENT_M
    gx, gy = np.meshgrid(g, g)
    verts = np.column_stack([gx.ravel(), gy.ravel(), -h.ravel()])
    n = h.shape[0]
    q = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    tris = np.concatenate([np.column_stack([q, q + 1, q + n]), np.column_stack([q + n + 1, q + n, q + 1])])
    return verts, tris


def render_fragment_frame(seed: int, mound: bool | None = None, pixels: tuple[int, int] = (WIDTH, HEIGHT),
                          noise_scale: float = 1.0, distance: tuple[float, float] = SENSOR_DISTANCE_M,
                          fov: tuple[float, float] = FOV_DEG) -> TofFrame:
    """Render the fragment pile of ``seed`` (deterministic) as an organized TOF frame on a
    sensor of ``pixels`` (width, height) over a field of view of ``fov`` (deg), with ``noise_scale``
    x its range noise, from ``distance`` (m, a uniform range) off the heap's axis. Truth
    records every fragment of at least 0.15 m that the sensor sees; the oversize ones are
    those the evaluation's domain keeps (exposed largest dimension >= 0.4 m)."""
    width, height = pixels
    rng = np.random.default_rng(10_000_019 + seed)
    heap_h, heap_r = rng.uniform(1.0, 1.6), rng.uniform(1.8, 2.4)
    pos, rot = _sensor(rng, 0.35 * heap_h, distance)
    n = int(round(2 * EXTENT_M / CELL_M)) + 1
    g = np.arange(n) * CELL_M - EXTENT_M
    gx, gy = np.meshgrid(g, g)
    base = 0.8 * heap_h * np.clip(1 - (np.hypot(gx, gy) / heap_r) ** 1.6, 0, None) ** 0.9  # the fines, Z up (m)
    top = base.copy()
    # the fragments: the power-law bulk, boulders on the face toward the sensor, maybe a mound
    lo, hi = FRAGMENT_SIZES_M
    e = 1 - FRAGMENT_EXPONENT
    order: list[tuple[str, float]] = []
    covered = 0.0
    while covered < 2.5 * np.pi * heap_r**2:  # cover the heap's footprint 2.5 times over
        d = (lo**e + rng.random() * (hi**e - lo**e)) ** (1 / e)
        order.append(("fragment", d))
        covered += 0.8 * np.pi * d * d / 4
    view_az = np.arctan2(-pos[1], -pos[0]) + np.pi  # direction from the pile toward the sensor
    want_mound = bool(rng.random() < 0.35) if mound is None else mound
    specials = [("boulder", rng.uniform(*BOULDER_SIZES_M)) for _ in range(int(rng.integers(3, 7)))]
    specials += [("mound", rng.uniform(0.6, 0.9))] if want_mound else []
    for kind, d in specials:  # in the second half of the deposition: the later, the less buried
        order.insert(int(rng.uniform(0.6, 1.0) * len(order)), (kind, d))
    frags: list[dict] = []
    big_xy: list[tuple[np.ndarray, float]] = []
    for kind, d in order:
        hull = _hull(rng, d, smooth=kind == "mound")
        if kind == "fragment":
            best = None
            for _ in range(6):  # the most hollow of a few landing spots
                rr, ang = heap_r * 1.05 * np.sqrt(rng.random()), rng.uniform(0, 2 * np.pi)
                xy = np.array([rr * np.cos(ang), rr * np.sin(ang)])
                c = _concavity(top, (xy[1] + EXTENT_M) / CELL_M, (xy[0] + EXTENT_M) / CELL_M, max(d, 0.15) / CELL_M)
                if best is None or c < best[0]:
                    best = (c, xy)
            xy, settle = best[1], rng.uniform(0.5, 0.9)
        else:
            for _ in range(200):
                ang = view_az + rng.uniform(-0.6, 0.6)
                rr = rng.uniform(0.2, heap_r * 0.8)
                xy = np.array([rr * np.cos(ang), rr * np.sin(ang)])
                if all(np.hypot(*(xy - q)) > 0.55 * (d + dq) for q, dq in big_xy):
                    break
            big_xy.append((xy, d))
            settle = rng.uniform(0.6, 1.0)
        z = _deposit(top, hull, xy, settle)
        if z is not None:
            frags.append({"kind": kind, "d": d, "hull": hull, "centre": np.array([xy[0], xy[1], z])})
    # fines fill the gaps between fragments and bank against them: a low percentile of the
    # surface over FINES_WINDOW_M (the fines settle among the fragments, they do not climb
    # a big rock), smoothed over FINES_SMOOTH_M, less a depth that varies over the pile
    coarse = ndimage.percentile_filter(top[::5, ::5], 20, size=int(FINES_WINDOW_M / (5 * CELL_M)) | 1)
    level = np.minimum(top, ndimage.zoom(coarse, n / coarse.shape[0], order=1)[:n, :n])
    below = ndimage.zoom(rng.uniform(*FINES_BELOW_M, size=(8, 8)), n / 8, order=1)[:n, :n]
    fines = np.maximum(base, ndimage.gaussian_filter(level, FINES_SMOOTH_M / CELL_M) - below)
    xyz, inten, inst = _image(frags, fines, pos, rot, width, height, fov, noise_scale, rng)
    s2w = np.eye(4)
    s2w[:3, :3], s2w[:3, 3] = rot, pos
    return TofFrame(xyz=xyz, intensity=inten, instance=inst, sensor_to_world=s2w,
                    boulders=_truth(frags, fines, inst, pos, rot, width, height, fov),
                    info={"pile": "fragments", "mound": want_mound, "heap_height_m": heap_h, "heap_radius_m": heap_r,
                          "fragments": len(frags), "sensor_distance_m": float(np.hypot(pos[0], pos[1])),
                          "fov_deg": [float(v) for v in fov]})


def _world_hull(f: dict) -> tuple[np.ndarray, np.ndarray]:
    """Return fragment ``f``'s hull vertices in the world (Z down, m) and its triangles."""
    p = f["hull"].points + f["centre"]
    return np.column_stack([p[:, 0], p[:, 1], -p[:, 2]]), f["hull"].simplices


def _image(frags, fines, pos, rot, width, height, fov, noise_scale, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Z-buffer the fragments and the fines into an organized frame with the SR4030-like
    amplitude, range noise, flying pixels at range jumps and stray returns; returns xyz
    (height, width, 3; sensor metres, NaN: no return), intensity and the truth instance."""
    verts, tris, ids = [], [], []
    base = 0
    fv, ft = _grid_triangles(fines, FINES_CELL)
    for k, (v, t) in enumerate([(fv, ft)] + [_world_hull(f) for f in frags]):
        verts.append(v)
        tris.append(t + base)
        ids.append(np.full(len(t), k, np.int64))
        base += len(v)
    sensor = (np.concatenate(verts) - pos) @ rot
    fx, fy = focal(width, height, fov)
    rng_img = np.full((height, width), np.inf)
    id_img = np.zeros((height, width), np.int64)
    cos_img = np.zeros((height, width))
    _raster(sensor, np.concatenate(tris), np.concatenate(ids), width, height, fx, fy, rng_img, id_img, cos_img)
    dirs_s = pixel_rays(width, height, fov)
    down = (dirs_s @ rot.T)[..., 2]
    t_ground = np.where(down > 1e-6, -pos[2] / np.maximum(down, 1e-6), np.inf)
    ground = ~np.isfinite(rng_img) & (t_ground < 15.0)  # flat ground beyond the grid
    rng_img = np.where(ground, t_ground, rng_img)
    cos_img = np.where(ground, down, cos_img)
    hit = np.isfinite(rng_img)
    # amplitude: reflectivity x cos(incidence) / range^2, on the SR4030-like scale
    refl_of = np.array([0.9] + [rng.uniform(0.25, 0.35) if f["kind"] == "mound" else rng.uniform(0.8, 1.2) for f in frags])
    refl = refl_of[id_img] * (1 + 0.1 * rng.normal(size=id_img.shape))
    inten = np.where(hit, 1.0e5 * refl * np.clip(cos_img, 0.05, 1) / np.maximum(rng_img, 0.3) ** 2, 0.0)
    noise = rng.normal(size=rng_img.shape) * noise_scale * (0.004 + 0.001 * np.where(hit, rng_img, 0))
    noisy = np.where(hit, rng_img + noise, np.nan)
    inst = id_img.astype(np.int32)
    # flying pixels: half the pixels on a range jump of > 0.1 m return a blend of both sides
    filled = np.nan_to_num(noisy, nan=15.0)
    jump = np.zeros(filled.shape, bool)
    jump[:, :-1] |= np.abs(np.diff(filled, axis=1)) > 0.1
    jump[:-1, :] |= np.abs(np.diff(filled, axis=0)) > 0.1
    mixed = jump & (rng.random(jump.shape) < 0.5)
    behind = np.maximum(filled, np.maximum(np.roll(filled, -1, axis=1), np.roll(filled, -1, axis=0)))
    w = rng.uniform(0.2, 0.8, jump.shape)
    noisy = np.where(mixed, w * filled + (1 - w) * behind, noisy)
    inten = np.where(mixed, 0.5 * inten, inten)
    inst = np.where(mixed, 0, inst)
    stray = rng.random(inst.shape) < 0.015  # weak returns off dust and multipath
    noisy = np.where(stray, rng.uniform(0.5, 9.0, inst.shape), noisy)
    inten = np.where(stray, rng.uniform(10, 400, inst.shape), inten)
    inst = np.where(stray, 0, inst)
    xyz = np.where(np.isfinite(noisy)[..., None], dirs_s * noisy[..., None], np.nan).astype(np.float32)
    inten = np.where(np.isfinite(noisy), inten, 0).astype(np.float32)
    return xyz, inten, inst


def _surface_samples(hull: ConvexHull, count: int, rng: np.random.Generator) -> np.ndarray:
    """Return ``count`` points (local frame, m) spread over the hull's surface by area."""
    tri = hull.points[hull.simplices]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    pick = rng.choice(len(tri), size=count, p=area / area.sum())
    a, b = rng.random((2, count))
    flip = a + b > 1
    a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
    t = tri[pick]
    return t[:, 0] + a[:, None] * (t[:, 1] - t[:, 0]) + b[:, None] * (t[:, 2] - t[:, 0])


def _around(surface: np.ndarray, f: dict) -> float:
    """Median height (m, Z up) of ``surface`` on a circle of 0.6 x fragment ``f``'s size around it."""
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    xy = f["centre"][:2] + 0.6 * f["d"] * np.column_stack([np.cos(ang), np.sin(ang)])
    ij = np.clip(np.round((xy[:, ::-1] + EXTENT_M) / CELL_M).astype(int), 0, surface.shape[0] - 1)
    return float(np.median(surface[ij[:, 0], ij[:, 1]]))


def _truth(frags, fines, instance, pos, rot, width, height, fov) -> list[dict]:
    """Truth records (``tof.render_frame``'s fields) of the fragments of at least 0.15 m
    that the sensor sees: exposed = on the surface, above the fines and outside every
    other fragment."""
    rng = np.random.default_rng(0)
    flat = instance.ravel()
    seen = np.bincount(flat, minlength=len(frags) + 1)
    centres = np.array([f["centre"] for f in frags])
    sizes = np.array([f["d"] for f in frags])
    fx, fy = focal(width, height, fov)
    out = []
    for k, f in enumerate(frags, start=1):
        if f["d"] < 0.15 or seen[k] == 0:
            continue
        pts = _surface_samples(f["hull"], 2000, rng) + f["centre"]
        ij = np.clip(np.round((pts[:, [1, 0]] + EXTENT_M) / CELL_M).astype(int), 0, fines.shape[0] - 1)
        free = pts[:, 2] > fines[ij[:, 0], ij[:, 1]]
        for o in np.flatnonzero(np.hypot(*(centres[:, :2] - f["centre"][:2]).T) < (sizes + f["d"]) / 2):
            if o != k - 1:
                eq = frags[o]["hull"].equations
                free &= ~np.all((pts - frags[o]["centre"]) @ eq[:, :3].T + eq[:, 3] <= 0, axis=1)
        dims = exposed_dims(pts[free])
        alone_rng = np.full((height, width), np.inf)
        alone_id = np.zeros((height, width), np.int64)
        v, t = _world_hull(f)
        _raster((v - pos) @ rot, t, np.ones(len(t), np.int64), width, height, fx, fy, alone_rng, alone_id,
                np.zeros((height, width)))
        lo_z = f["hull"].points[:, 2].min() + f["centre"][2]
        hi_z = f["hull"].points[:, 2].max() + f["centre"][2]
        centre_s = (np.array([f["centre"][0], f["centre"][1], -f["centre"][2]]) - pos) @ rot
        idx = np.flatnonzero(flat == k)
        out.append({
            "id": k, "mound": f["kind"] == "mound", "point_indices": idx.tolist(),
            "centre_sensor_m": centre_s.tolist(), "dims_m": dims, "diameter_m": float(f["d"]),
            "exposed_fraction": float(free.mean()), "range_m": float(np.linalg.norm(centre_s)),
            "visible_points": int(idx.size), "pixels_alone": int(max((alone_id > 0).sum(), idx.size)),
            # nearly flush: more than 45 % of its height under the pile around it
            "flush": bool(_around(fines, f) - lo_z > 0.45 * (hi_z - lo_z)),
            "angular": f["kind"] != "mound",
        })
    return out
