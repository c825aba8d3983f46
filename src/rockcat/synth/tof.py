"""A synthetic TOF capture of a broken-rock pile (SR4030-like, organized frame).

World frame: X east, Y north, Z down (so the shared ray caster applies); the pile
stands on the ground Z = 0. The sensor (176 x 144 pixels, 43.6 x 34.6 deg) looks at
the pile from 3-6 m, slightly down. The pile is a heap heightfield with cobbles
rasterised into it; boulders (0.35-1.2 m) are analytic convex solids, angular or
rounded, partly embedded; optionally a boulder-shaped dirt mound of low reflectivity.
Amplitude (``intensity``) = reflectivity x cos(incidence) / range^2, scaled like an
SR4030 (pile at 4 m ~ 2000-8000); range noise grows with distance; mixed pixels at
depth edges; low-intensity stray points in front of and behind the pile.
Points are written in the sensor frame (x right, y down, z forward, metres).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rockcat.synth import heightmap
from rockcat.synth.rover import _facets, _rotation

WIDTH, HEIGHT = 176, 144
SENSOR_DISTANCE_M = (3.2, 5.0)  # sensor from the heap's axis (m), drawn per frame
FOV_DEG = (43.6, 34.6)  # the SR4030's field of view (deg, across and down)


@dataclass
class TofFrame:
    """An organized frame: xyz (H, W, 3) sensor metres (NaN: no return), intensity (H, W),
    truth instance (H, W) and boulder records, sensor pose."""

    xyz: np.ndarray
    intensity: np.ndarray
    instance: np.ndarray
    boulders: list[dict[str, Any]]
    sensor_to_world: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)


def range_noise_m(range_m: np.ndarray) -> np.ndarray:
    """Return the SR4030-like range noise sigma (m) at ``range_m`` (m), for a noise scale of 1:
    3 mm plus 1.5 mm per metre."""
    return 0.003 + 0.0015 * range_m


def focal(width: int, height: int, fov: tuple[float, float] = FOV_DEG) -> tuple[float, float]:
    """Return the focal lengths (pixels) across and down a ``width`` x ``height`` frame
    over a field of view of ``fov`` (deg, across and down)."""
    return (width / 2) / np.tan(np.radians(fov[0] / 2)), (height / 2) / np.tan(np.radians(fov[1] / 2))


def pixel_rays(width: int, height: int, fov: tuple[float, float] = FOV_DEG) -> np.ndarray:
    """Return each pixel's unit ray (height, width, 3) in the sensor frame (x right, y down,
    z forward) over a field of view of ``fov`` (deg)."""
    fx, fy = focal(width, height, fov)
    uu, vv = np.meshgrid((np.arange(width) - (width - 1) / 2) / fx, (np.arange(height) - (height - 1) / 2) / fy)
    rays = np.stack([uu, vv, np.ones_like(uu)], -1)
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def exposed_dims(points: np.ndarray) -> list[float]:
    """Return the truth's principal dimensions (m, largest first) of a boulder's exposed
    surface ``points``: full extents along their principal axes (zeros for 10 points or fewer)."""
    if len(points) <= 10:
        return [0.0, 0.0, 0.0]
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    return sorted(np.ptp((points - c) @ vt.T, axis=0).tolist(), reverse=True)


def _sensor(rng, aim_height, distance=SENSOR_DISTANCE_M):
    dist = rng.uniform(*distance)
    height = rng.uniform(2.0, 2.8)  # machine-mounted, looking down at the pile face
    az = rng.uniform(0, 2 * np.pi)
    pos = np.array([-dist * np.cos(az), -dist * np.sin(az), -height])
    fwd = -pos.copy()
    fwd[2] = height - aim_height  # Z down: the aim point is below the sensor
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, -1.0])  # up is -Z
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    rot = np.column_stack([right, down, fwd])  # sensor axes in world
    return pos, rot


def solid(rng, c_xy: np.ndarray, d: float, is_mound: bool, surface) -> dict[str, Any]:
    """Return a boulder (or, ``is_mound``, a dirt mound) of size ``d`` (m) centred over
    ``c_xy`` on the surface ``surface(x, y)`` (Z-down height): an ellipsoid, angular
    (facets) six times in ten, partly embedded, its reflectivity drawn."""
    a = d / 2
    ax = np.array([a, a * rng.uniform(0.65, 1.0), a * rng.uniform(0.5, 0.85)])
    if is_mound:
        ax[2] = a * 0.55
    embed = rng.uniform(0.05, 0.6) if not is_mound else 0.35
    hz = surface(*c_xy)
    centre = np.array([c_xy[0], c_xy[1], -(hz + ax[2] * (1 - 2 * embed))])
    rot_b = _rotation(rng.uniform(0, np.pi), rng.uniform(0, 0.5), rng)
    fac = np.zeros((8, 4))
    f = _facets(rng, ax, bool(rng.random() < 0.6) and not is_mound)
    fac[: len(f)] = f
    return {"centre": centre, "axes": ax, "rot": rot_b, "facets": fac, "nf": len(f), "d": d, "embed": embed,
            "mound": is_mound, "refl": rng.uniform(0.25, 0.35) if is_mound else rng.uniform(0.8, 1.2)}


def render_frame(seed: int, mound: bool | None = None, pixels: tuple[int, int] = (WIDTH, HEIGHT),
                 noise_scale: float = 1.0, distance: tuple[float, float] = SENSOR_DISTANCE_M,
                 fov: tuple[float, float] = FOV_DEG) -> TofFrame:
    """Render the capture of ``seed`` (deterministic) on a sensor of ``pixels`` (width, height)
    over a field of view of ``fov`` (deg, across and down), with range noise ``noise_scale`` x the SR4030-like model,
    the sensor ``distance`` (m, a uniform range) from the heap's axis."""
    width, height = pixels
    rng = np.random.default_rng(seed)
    heap_h = rng.uniform(1.0, 1.6)
    heap_r = rng.uniform(1.8, 2.4)
    pos, rot = _sensor(rng, 0.35 * heap_h, distance)
    # heap heightfield: a broad mound with cobbles
    cell = 0.02
    n = 300
    x0 = y0 = -3.0
    gx, gy = np.meshgrid(x0 + cell * np.arange(n), y0 + cell * np.arange(n))
    r = np.hypot(gx, gy)
    hm = heap_h * np.clip(1 - (r / heap_r) ** 1.5, 0, None) ** 0.8
    for _ in range(900):
        cx, cy = rng.uniform(-2.6, 2.6, 2)
        cr = rng.uniform(0.04, 0.16)
        d2 = ((gx - cx) ** 2 + (gy - cy) ** 2) / cr**2
        cap = cr * 0.6 * np.sqrt(np.clip(1 - d2, 0, None))
        hm = np.maximum(hm, np.where(d2 < 1, np.interp(np.hypot(cx, cy), [0, heap_r], [heap_h, 0]) * 0 + cap +
                                     heap_h * max(0.0, 1 - (np.hypot(cx, cy) / heap_r) ** 1.5) ** 0.8, 0))
    hm = hm.astype(np.float64)
    slope = float(np.max(np.hypot(*np.gradient(hm, cell)))) * 1.2 + 0.1

    def surface(x, y):
        return float(heightmap.sample(hm, x0, y0, cell, x, y))

    # boulders on the face toward the sensor
    view_az = np.arctan2(-pos[1], -pos[0]) + np.pi  # direction from pile to sensor
    count = int(rng.integers(3, 7))
    solids = []
    want_mound = bool(rng.random() < 0.35) if mound is None else mound
    for k in range(count + (1 if want_mound else 0)):
        is_mound = want_mound and k == count
        for _ in range(200):
            d = rng.uniform(0.35, 1.2) if not is_mound else rng.uniform(0.6, 0.9)
            ang = view_az + rng.uniform(-0.55, 0.55)
            rr = rng.uniform(0.2, heap_r * 0.8)
            c_xy = np.array([rr * np.cos(ang), rr * np.sin(ang)])
            if all(np.hypot(*(c_xy - s["centre"][:2])) > 0.55 * (d + s["d"]) for s in solids):
                break
        solids.append(solid(rng, c_xy, d, is_mound, surface))
    frame = _render(rng, hm, x0, y0, cell, slope, surface, pos, rot, solids, width, height, noise_scale, fov)
    frame.info.update({"heap_height_m": heap_h, "heap_radius_m": heap_r, "mound": want_mound,
                       "sensor_distance_m": float(np.hypot(pos[0], pos[1]))})
    return frame


def _render(rng, hm, x0, y0, cell, slope, surface, pos, rot, solids, width, height, noise_scale, fov,
            walls=None) -> TofFrame:
    """Ray-cast a frame of ``width`` x ``height`` over a field of view of ``fov`` (deg) from the sensor at ``pos`` (world, m) with
    axes ``rot``: the heightfield ``hm`` (Z-down heights over a grid at ``x0``, ``y0`` of
    ``cell`` m; ``surface(x, y)`` samples it), the ``solids`` (boulders and mounds) and
    optionally ``walls(pos, dirs)`` -> (distance, class, normal) per ray of rock surfaces
    that are not the pile (inf where a ray misses them). Returns the frame with its truth;
    ``info["surface"]`` holds each pixel's class (0 pile or nothing, else the walls')."""
    dirs_s = pixel_rays(width, height, fov)
    dirs = dirs_s.reshape(-1, 3) @ rot.T
    # the ground beyond the heightmap is flat (edge value 0 there)
    depth = heightmap.cast(pos, dirs, hm, x0, y0, cell, slope, 15.0)
    wall_cls = np.zeros(len(dirs), np.int8)
    wall_n = None
    if walls is not None:
        t_w, cls_w, wall_n = walls(pos, dirs)
        nearer = t_w < depth
        depth = np.where(nearer, t_w, depth)
        wall_cls = np.where(nearer, cls_w, 0).astype(np.int8)
    ids = np.zeros(len(dirs), np.int64)
    which = np.full(len(dirs), -1, np.int64)
    cen = np.array([s["centre"] for s in solids]).reshape(-1, 3)
    axs = np.array([s["axes"] for s in solids]).reshape(-1, 3)
    rts = np.array([s["rot"] for s in solids]).reshape(-1, 3, 3)
    fcs = np.array([s["facets"] for s in solids]).reshape(-1, 8, 4)
    nfs = np.array([s["nf"] for s in solids], np.int64)
    full = heightmap.cast_solids(pos, dirs, cen, axs, rts, fcs, nfs, hm, x0, y0, cell, depth, ids, which)
    hit = np.isfinite(depth)
    pts = pos + dirs * np.where(hit, depth, 0)[:, None]
    # normals for intensity: solids analytic, heightmap by finite differences
    from rockcat.synth.raycast import rock_normal

    normals = np.zeros_like(pts)
    for i in np.flatnonzero(hit):
        b = ids[i] - 1
        if b >= 0:
            normals[i] = rock_normal(pts[i], cen[b], axs[b], rts[b], fcs[b], which[i])
        elif wall_cls[i]:
            normals[i] = wall_n[i]
        else:
            e = 0.02
            dhx = (surface(pts[i, 0] + e, pts[i, 1]) - surface(pts[i, 0] - e, pts[i, 1])) / (2 * e)
            dhy = (surface(pts[i, 0], pts[i, 1] + e) - surface(pts[i, 0], pts[i, 1] - e)) / (2 * e)
            nrm = np.array([dhx, dhy, -1.0])
            normals[i] = nrm / np.linalg.norm(nrm)
    cosi = np.abs(np.sum(normals * -dirs, axis=1))
    refl = np.where(ids > 0, np.array([0.0] + [s["refl"] for s in solids])[ids], 1.0)
    refl = refl * (1 + 0.1 * rng.normal(size=refl.shape))
    rng_m = np.where(hit, depth, np.nan)
    intensity = 1.0e5 * refl * np.clip(cosi, 0.05, 1) / np.maximum(rng_m, 0.3) ** 2
    # range noise growing with distance, along the ray
    noisy = rng_m + rng.normal(size=rng_m.shape) * noise_scale * range_noise_m(np.nan_to_num(rng_m))
    img_r = noisy.reshape(height, width)
    inten = np.nan_to_num(intensity, nan=0.0).reshape(height, width)
    inst = ids.reshape(height, width).astype(np.int32)
    # mixed pixels at depth edges: a blend of the two depths, weaker return
    jump = np.zeros((height, width), bool)
    jump[:, 1:] |= np.abs(np.diff(np.nan_to_num(img_r, nan=20.0), axis=1)) > 0.15
    jump[1:, :] |= np.abs(np.diff(np.nan_to_num(img_r, nan=20.0), axis=0)) > 0.15
    mixed = jump & (rng.random(jump.shape) < 0.5)
    far_r = np.maximum(np.roll(np.nan_to_num(img_r, nan=12.0), 1, axis=1), np.nan_to_num(img_r, nan=12.0))
    alpha = rng.uniform(0.2, 0.8, jump.shape)
    img_r = np.where(mixed, alpha * np.nan_to_num(img_r, nan=12.0) + (1 - alpha) * far_r, img_r)
    inten = np.where(mixed, np.maximum(inten, np.roll(inten, 1, axis=1)) * 0.5, inten)
    inst = np.where(mixed, 0, inst)
    # stray low-intensity points in front of and behind the pile
    stray = rng.random((height, width)) < 0.02
    img_r = np.where(stray, rng.uniform(0.4, 9.0, stray.shape), img_r)
    inten = np.where(stray, rng.uniform(20, 450, stray.shape), inten)
    inst = np.where(stray, 0, inst)
    xyz = dirs_s * img_r[..., None]
    xyz = np.where(np.isfinite(img_r)[..., None], xyz, np.nan).astype(np.float32)
    inten = np.where(np.isfinite(img_r), inten, 0).astype(np.float32)
    # truth: exposed surface fraction, principal dimensions of the exposed part
    boulders = []
    g = rng.normal(size=(4000, 3))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    for b, s in enumerate(solids):
        surf_local = g * s["axes"]
        if s["nf"]:
            f = s["facets"][: s["nf"]]
            scale = np.min(np.where(surf_local @ f[:, :3].T > 0, f[:, 3] / np.maximum(surf_local @ f[:, :3].T, 1e-9), 1.0), axis=1)
            surf_local = surf_local * np.minimum(scale, 1.0)[:, None]
        surf = surf_local @ s["rot"].T + s["centre"]
        above = np.array([-p[2] > surface(p[0], p[1]) for p in surf])
        exposed = surf[above]
        idx = np.flatnonzero(inst.ravel() == b + 1)
        dims = exposed_dims(exposed)
        centre_s = (s["centre"] - pos) @ rot  # sensor frame
        boulders.append({
            "id": b + 1, "mound": bool(s["mound"]), "point_indices": idx.tolist(),
            "centre_sensor_m": centre_s.tolist(), "dims_m": dims, "diameter_m": float(s["d"]),
            "exposed_fraction": float(above.mean()), "range_m": float(np.linalg.norm(centre_s)),
            "visible_points": int(idx.size), "pixels_alone": int(full[b]),
            "flush": bool(s["embed"] > 0.45), "angular": bool(s["nf"] > 0),
        })
    s2w = np.eye(4)
    s2w[:3, :3] = rot
    s2w[:3, 3] = pos
    surface_cls = np.where(np.isfinite(img_r) & ~stray & ~mixed, wall_cls.reshape(height, width), 0)
    return TofFrame(xyz=xyz, intensity=inten, instance=inst, boulders=boulders, sensor_to_world=s2w,
                    info={"surface": surface_cls.astype(np.int8), "fov_deg": [float(v) for v in fov]})
