"""A synthetic MER Navcam scene: FFL image, XYL product and per-rock truth.

Physics, not tuning: a Navcam-like CAHV camera 1.5 m above an undulating (sometimes
steep) terrain, rocks with an exponential size-frequency law (some angular, some
touching, partly embedded), Lambertian shading from the label's sun with cast
shadows, albedo texture, shot and read noise. The XYZ product is the true surface
point plus stereo-like range noise (sigma = k r^2, spatially correlated like a
correlation window) and (0,0,0) nulls where real products have them: beyond the
stereo range, the strip without stereo overlap, textureless pixels, and just above
the top edge of tall rocks (occlusion in the other eye).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage as ndi

# XYZ range noise sigma = k r^2 (1/m): 0.05 m at 10 m, about 0.1 px of disparity for Navcam
# (0.20 m baseline, 0.82 mrad pixels); correlators on real Navcam pairs do 0.1-0.3 px.
STEREO_NOISE = 0.0005

from rockcat.camera import CAHV
from rockcat.synth import raycast


@dataclass
class RoverScene:
    """A rendered scene: 12-bit DN image, XYZ (NaN nulls), truth mask and rocks."""

    dn: np.ndarray
    xyz: np.ndarray
    instance: np.ndarray
    rocks: list[dict[str, Any]]
    camera: CAHV
    sun_azimuth_deg: float
    sun_elevation_deg: float
    steep: bool
    info: dict[str, Any] = field(default_factory=dict)


def _facets(rng: np.random.Generator, ax: np.ndarray, angular: bool) -> np.ndarray:
    out = np.zeros((8, 4))
    if not angular:
        return out[:0]
    k = rng.integers(4, 9)
    for i in range(k):
        n = rng.normal(size=3)
        n[2] = abs(n[2]) * -0.5 if i % 2 else n[2]
        n /= np.linalg.norm(n)
        # cut at 60-85 % of the ellipsoid's extent along n
        ext = np.sqrt(np.sum((n * ax) ** 2))
        out[i, :3] = n
        out[i, 3] = ext * rng.uniform(0.6, 0.85)
    return out[:k]


def _rotation(yaw: float, tilt: float, rng: np.random.Generator) -> np.ndarray:
    cz, sz = np.cos(yaw), np.sin(yaw)
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    axis = rng.normal(size=3)
    axis[2] = 0
    axis /= np.linalg.norm(axis) + 1e-12
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rt = np.eye(3) + np.sin(tilt) * k + (1 - np.cos(tilt)) * k @ k
    return rt @ rz


def render(seed: int, size: int = 1024, n_rocks: int | None = None, stereo_noise: float = STEREO_NOISE) -> RoverScene:
    """Render the scene of ``seed`` (deterministic) at ``size`` x ``size`` pixels, with XYZ range
    noise sigma = ``stereo_noise`` x r^2 (m, r in m)."""
    rng = np.random.default_rng(seed)
    steep = bool(rng.random() < 0.3)
    # terrain: long undulations, short bumps, and for steep scenes a tilt of 12-25 deg
    waves = []
    for amp, lam in ((0.35, 25.0), (0.15, 9.0), (0.05, 3.0), (0.015, 1.0)):
        for _ in range(2):
            th = rng.uniform(0, 2 * np.pi)
            k = 2 * np.pi / (lam * rng.uniform(0.7, 1.3))
            waves.append((amp * rng.uniform(0.5, 1.0), k * np.cos(th), k * np.sin(th), rng.uniform(0, 2 * np.pi)))
    cam_az = rng.uniform(-180, 180)
    if steep:
        slope = np.tan(np.radians(rng.uniform(12, 25)))
        up_az = np.radians(cam_az + rng.uniform(-40, 40))  # the slope rises ahead of the camera
        # a tilt as a very long wave is not bounded; use a linear term via a huge-wavelength sine
        L = 400.0
        waves.append((slope * L / (2 * np.pi), 2 * np.pi / L * np.cos(up_az), 2 * np.pi / L * np.sin(up_az), 0.0))
    waves = np.asarray(waves, float)
    waves[:, 3] -= 0.0
    h0 = raycast.terrain_h(0.0, 0.0, waves)
    # shift so the rover stands at h = 0: add a constant via phase-free offset
    offset = -h0
    max_slope = float(np.sum(np.abs(waves[:, 0]) * np.hypot(waves[:, 1], waves[:, 2])))

    def ground_h(x, y):
        return raycast.terrain_h(x, y, waves) + offset

    cam_el = float(rng.choice([-38.0, -30.0, -20.0, -12.0], p=[0.3, 0.3, 0.25, 0.15]))
    focal = (size / 2) / np.tan(np.radians(45.0 / 2))
    cam_pos = np.array([0.0, 0.0, -(1.5 + ground_h(0.0, 0.0))])
    cam = CAHV.looking(cam_pos, cam_az, cam_el, focal, size, size)
    sun_el = float(rng.uniform(25, 70))
    sun_az = float(rng.uniform(0, 360))
    sun = np.array([np.cos(np.radians(sun_el)) * np.cos(np.radians(sun_az)),
                    np.cos(np.radians(sun_el)) * np.sin(np.radians(sun_az)), -np.sin(np.radians(sun_el))])

    # rocks: exponential size-frequency law at a fixed areal density, placed where the
    # camera sees the ground (rejection sampling in the view footprint)
    far = 28.0 if cam_el > -25 else min(28.0, 1.5 / np.tan(np.radians(max(-cam_el - 22.5, 2.0))) * 1.3)
    near = max(1.0, 1.5 / np.tan(np.radians(min(-cam_el + 22.5, 89.0))))
    area = 0.5 * np.radians(52) * (far ** 2 - near ** 2)
    count = n_rocks if n_rocks is not None else int(min(max(area * rng.uniform(3.0, 8.0), 40), 350))
    centres, axes, rots, facets_l, nfs, albedo, touching = [], [], [], [], [], [], []
    placed: list[tuple[np.ndarray, float]] = []
    attempts = 0
    while len(centres) < count and attempts < count * 60:
        attempts += 1
        d = min(0.04 + rng.exponential(0.10), 1.4)
        if rng.random() < 0.04:
            d = rng.uniform(0.4, 1.0)
        touch = bool(placed) and rng.random() < 0.2
        if touch:
            other, orad = placed[rng.integers(len(placed))]
            ang = rng.uniform(0, 2 * np.pi)
            xy = other[:2] + (orad + d / 2) * 0.92 * np.array([np.cos(ang), np.sin(ang)])
        else:
            rr = np.sqrt(rng.uniform(near ** 2, far ** 2))
            aa = np.radians(cam_az + rng.uniform(-26, 26))
            xy = np.array([rr * np.cos(aa), rr * np.sin(aa)])
        if np.hypot(*xy) < 1.0:
            continue
        pz = -ground_h(*xy)
        ln, sm = cam.project(np.array([[xy[0], xy[1], pz]]))
        if not (-20 < ln[0] < size + 20 and -20 < sm[0] < size + 20):
            continue
        ok = all(np.hypot(*(xy - c[:2])) > 0.85 * (d / 2 + r) for c, r in placed)
        if not ok:
            continue
        a_ = d / 2
        b_ = a_ * rng.uniform(0.6, 1.0)
        c_ = a_ * rng.uniform(0.45, 0.9)
        embed = rng.uniform(0.1, 0.45)
        hz = ground_h(*xy)
        centre = np.array([xy[0], xy[1], -(hz + c_ * (1 - 2 * embed) + 0.0)])
        # centre height: top at hz + c_*(2-2*embed)... keep the centre c_*(1-2 embed) above ground
        rot = _rotation(rng.uniform(0, np.pi), rng.uniform(0, 0.35), rng)
        angular = bool(rng.random() < 0.5)
        fac = _facets(rng, np.array([a_, b_, c_]), angular)
        centres.append(centre)
        axes.append((a_, b_, c_))
        rots.append(rot)
        f8 = np.zeros((8, 4))
        f8[: len(fac)] = fac
        facets_l.append(f8)
        nfs.append(len(fac))
        albedo.append(float(rng.choice([rng.uniform(0.45, 0.8), rng.uniform(1.15, 1.6)], p=[0.6, 0.4])))
        touching.append(touch)
        placed.append((centre, a_))
    centres = np.asarray(centres, float).reshape(-1, 3)
    axes = np.asarray(axes, float).reshape(-1, 3)
    rots = np.asarray(rots, float).reshape(-1, 3, 3)
    facets = np.asarray(facets_l, float).reshape(-1, 8, 4)
    nfs = np.asarray(nfs, np.int64)
    radii = axes.max(axis=1) * 1.001 if len(axes) else np.zeros(0)

    lines, samples = np.mgrid[0:size, 0:size]
    dirs = cam.rays(lines, samples).reshape(-1, 3)
    waves_off = np.vstack([waves, [0.0, 0.0, 0.0, 0.0]])
    # fold the constant offset in as a zero-frequency wave: A sin(phase) = offset
    waves_off[-1] = (offset, 0.0, 0.0, np.pi / 2)
    depth = raycast.cast_terrain(cam_pos, dirs, waves_off, max_slope, 80.0)
    ids = np.zeros(size * size, np.int64)
    which = np.full(size * size, -1, np.int64)
    boxes = np.zeros((len(centres), 4), np.int64)
    for r in range(len(centres)):
        ln, sm = cam.project(centres[r][None])
        dist = np.linalg.norm(centres[r] - cam_pos)
        rad = focal * radii[r] / max(dist - radii[r], 0.05) + 3
        boxes[r] = (int(ln[0] - rad), int(ln[0] + rad) + 1, int(sm[0] - rad), int(sm[0] + rad) + 1)
    full = raycast.cast_rocks(cam_pos, dirs, (size, size), boxes, centres, axes, rots, facets, nfs, waves_off,
                              depth, ids, which)
    rad = raycast.shade(cam_pos, dirs, depth, ids, which, centres, axes, rots, facets, nfs, radii, waves_off, sun,
                        np.asarray(albedo, float), seed % 100000, 0.22)
    rad = rad.reshape(size, size)
    sky = rad < 0
    elev = np.degrees(np.arcsin(np.clip(-dirs[:, 2], -1, 1))).reshape(size, size)
    exposure = 1500.0 / (0.22 + 0.78 * max(np.sin(np.radians(sun_el)), 0.2))
    signal = np.where(sky, 2600.0 - 15.0 * np.clip(elev, 0, 40), rad * exposure)
    signal = signal * (1 + 0.04 * (ndi.gaussian_filter(rng.normal(size=signal.shape), 40) * 10))  # vignetting-like
    noisy = signal + rng.normal(size=signal.shape) * np.sqrt(np.maximum(signal, 0) / 4.0 + 16.0)
    dn = np.clip(np.round(noisy), 1, 4095).astype(np.int16)

    # XYZ with stereo-like noise and nulls
    t = depth.reshape(size, size)
    pts = cam_pos + dirs.reshape(size, size, 3) * np.where(np.isfinite(t), t, 0)[..., None]
    corr = ndi.gaussian_filter(rng.normal(size=(size, size)), 3.0)
    corr /= corr.std() + 1e-12
    sigma = stereo_noise * np.where(np.isfinite(t), t, 0) ** 2
    pts = pts + dirs.reshape(size, size, 3) * (corr * sigma)[..., None]
    null = ~np.isfinite(t) | (t > 40.0)
    null[:, : max(size // 40, 1)] = True  # left strip without stereo overlap
    tex = ndi.uniform_filter(dn.astype(float), 7)
    tex2 = np.sqrt(np.maximum(ndi.uniform_filter(dn.astype(float) ** 2, 7) - tex ** 2, 0))
    null |= (tex2 < 0.004 * tex) & (rng.random((size, size)) < 0.8)  # textureless
    inst = ids.reshape(size, size)
    below = np.roll(inst, -1, axis=0)
    top_edge = (inst == 0) & (below > 0)
    null |= ndi.binary_dilation(top_edge, structure=np.ones((5, 1), bool), origin=(2, 0)) & (inst == 0)
    xyz = np.where(null[..., None], np.nan, pts).astype(np.float32)

    # truth per rock
    rocks = []
    vis = np.bincount(inst.ravel(), minlength=len(centres) + 1)
    g = np.linspace(-1, 1, 20)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    grid = grid[np.sum(grid ** 2, axis=1) <= 1.0]
    for r in range(len(centres)):
        if vis[r + 1] == 0:
            continue
        loc = grid * axes[r]
        inside = np.all(loc @ facets[r, : nfs[r], :3].T <= facets[r, : nfs[r], 3], axis=1) if nfs[r] else np.ones(len(loc), bool)
        pw = loc[inside] @ rots[r].T + centres[r]
        hz = np.array([ground_h(x, y) for x, y in pw[:, :2]])
        exposed = pw[-pw[:, 2] > hz]
        if len(exposed) < 3:
            continue
        cxy = centres[r][:2]
        gx, gy = raycast.terrain_grad(cxy[0], cxy[1], waves_off)
        nup = np.array([gx, gy, -1.0]) / np.sqrt(gx * gx + gy * gy + 1)  # up normal (Z down)
        gpt = np.array([cxy[0], cxy[1], -ground_h(*cxy)])
        height = float(np.max((exposed - gpt) @ nup))
        rel = exposed - cam_pos
        az = np.arctan2(np.median(rel[:, 1]), np.median(rel[:, 0]))
        across = rel[:, 0] * -np.sin(az) + rel[:, 1] * np.cos(az)
        along = rel[:, 0] * np.cos(az) + rel[:, 1] * np.sin(az)
        rocks.append({
            "id": r + 1,
            "centre_m": [float(v) for v in exposed.mean(axis=0)],
            "width_m": float(across.max() - across.min()),
            "length_m": float(along.max() - along.min()),
            "height_m": height,
            "diameter_m": float(2 * axes[r, 0]),
            "range_m": float(np.linalg.norm(exposed.mean(axis=0) - cam_pos)),
            "visible_fraction": float(vis[r + 1] / max(full[r], 1)),
            "pixels": int(vis[r + 1]),
            "angular": bool(nfs[r] > 0),
            "touching": bool(touching[r]),
        })
    return RoverScene(dn=dn, xyz=xyz, instance=inst.astype(np.int32), rocks=rocks, camera=cam,
                      sun_azimuth_deg=sun_az, sun_elevation_deg=sun_el, steep=steep,
                      info={"camera_elevation_deg": cam_el, "camera_azimuth_deg": cam_az, "n_rocks_placed": len(centres)})
