"""A synthetic TOF capture of a drawpoint: the muck pile as it spills out of the opening
into the drive, with the rock around it in view (a third scene family, held out from
tuning).

World frame: X across the drive, Y into the drawpoint, Z down; the drive floor is Z = 0
and the drawpoint's opening is the plane Y = 0. In view besides the pile: the
drawpoint's side walls (X = +-W/2, Y > 0) and roof (Z = -H), the drive's wall around
the opening with the brow above it (Y = 0), the drive's roof overhead (Y < 0), and the
floor beyond the pile's toe. The walls are blasted rock: rough, with bumps of 0.3-1.2 m
and up to about 0.15 m, which is what a curvature score mistakes for boulders. The pile
rises from its toe in the drive at the angle of repose (38 deg) to near the roof at the
back, with cobbles and 3-6 analytic boulders on its face. The sensor stands on a loader
3-6 m in front of the toe, 1.6-2.4 m up, aimed at the upper pile so the brow is in the
top of the frame. Range noise, mixed pixels at depth edges and stray points as in
``tof.py`` (shared code: ``tof._render``).

The truth marks every pixel's surface: 0 pile, 1 side wall, 2 roof, 3 brow and drive
wall, 4 floor beyond the toe, 5 a machine part in view (``SURFACES``; the site effect
``machine`` of ``tof_site``).
"""

from __future__ import annotations

import numpy as np

from rockcat.synth import heightmap
from rockcat.synth.tof import FOV_DEG, HEIGHT, WIDTH, TofFrame, _render, solid

SURFACES = {1: "wall", 2: "roof", 3: "brow", 4: "floor", 5: "machine"}
REPOSE = np.tan(np.radians(38.0))  # the muck's angle of repose
DEPTH_M = 8.0  # the drawpoint's length modelled behind the opening


def _bumps(rng, count: int = 6):
    """Return a rough-rock offset field f(u, v) -> metres (toward the open space)."""
    k = rng.uniform(2 * np.pi / 1.2, 2 * np.pi / 0.3, count)
    ang = rng.uniform(0, np.pi, count)
    ph = rng.uniform(0, 2 * np.pi, count)
    amp = rng.uniform(0.02, 0.05, count)

    def f(u, v):
        out = np.zeros_like(u)
        for kk, a, p, m in zip(k, ang, ph, amp):
            out += m * np.sin(kk * (u * np.cos(a) + v * np.sin(a)) + p)
        return out
    return f


def _walls(width: float, h_dp: float, h_drive: float, rng):
    """Return walls(pos, dirs) -> (distance, class, normal) of the rock around the pile."""
    half = width / 2
    # (normal into the open space, offset d of n.p = d, class, in-plane axes for the bumps, validity)
    def in_drawpoint(p):  # between the opening and the drawpoint's back
        return (p[:, 1] >= 0) & (p[:, 1] <= DEPTH_M)

    def side(p):  # a side wall: from the floor up to the drawpoint's roof
        return in_drawpoint(p) & (p[:, 2] >= -h_dp) & (p[:, 2] <= 0)

    planes = [
        (np.array([1.0, 0, 0]), -half, 1, (1, 2), side),
        (np.array([-1.0, 0, 0]), -half, 1, (1, 2), side),
        (np.array([0, 0, 1.0]), -h_dp, 2, (0, 1), lambda p: in_drawpoint(p) & (np.abs(p[:, 0]) <= half)),
        (np.array([0, 0, 1.0]), -h_drive, 2, (0, 1), lambda p: (p[:, 1] < 0) & (p[:, 1] > -15)),
        (np.array([0, -1.0, 0]), 0.0, 3, (0, 2), lambda p: ((np.abs(p[:, 0]) >= half) | (p[:, 2] < -h_dp))
         & (p[:, 2] >= -h_drive) & (p[:, 2] <= 0)),
    ]
    rough = [_bumps(rng) for _ in planes]

    def cast(pos, dirs):
        best = np.full(len(dirs), np.inf)
        cls = np.zeros(len(dirs), np.int8)
        nrm = np.zeros((len(dirs), 3))
        for (n, d, c, (iu, iv), valid), f in zip(planes, rough):
            den = dirs @ n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(den < -1e-9, (d - pos @ n) / den, np.inf)
            p = pos + dirs * np.where(np.isfinite(t), t, 0)[:, None]
            off = f(p[:, iu], p[:, iv])
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(den < -1e-9, (d + off - pos @ n) / den, np.inf)
            p = pos + dirs * np.where(np.isfinite(t), t, 0)[:, None]
            ok = np.isfinite(t) & (t > 0.05) & valid(p) & (t < best)
            best = np.where(ok, t, best)
            cls = np.where(ok, c, cls)
            # the bumps tilt the normal: the offset field's gradient along the plane
            e = 0.01
            gu = (f(p[:, iu] + e, p[:, iv]) - f(p[:, iu] - e, p[:, iv])) / (2 * e)
            gv = (f(p[:, iu], p[:, iv] + e) - f(p[:, iu], p[:, iv] - e)) / (2 * e)
            tilt = np.tile(n, (len(dirs), 1))
            tilt[:, iu] -= gu
            tilt[:, iv] -= gv
            tilt /= np.linalg.norm(tilt, axis=1, keepdims=True)
            nrm = np.where(ok[:, None], tilt, nrm)
        return best, cls, nrm
    return cast


def render_drawpoint_frame(seed: int, mound: bool | None = None, pixels: tuple[int, int] = (WIDTH, HEIGHT),
                           noise_scale: float = 1.0, distance: tuple[float, float] = (3.0, 6.0),
                           fov: tuple[float, float] = FOV_DEG) -> TofFrame:
    """Render drawpoint capture ``seed`` (deterministic) on a sensor of ``pixels`` over a
    field of view of ``fov`` (deg, across and down), ``distance`` (m) from the pile's toe."""
    width, height = pixels
    rng = np.random.default_rng(900_000 + seed)
    w = rng.uniform(3.8, 4.6)
    h_dp = rng.uniform(3.2, 3.8)
    h_drive = h_dp + rng.uniform(0.4, 1.0)
    y_toe = -rng.uniform(1.5, 2.5)
    cell = 0.02
    x0, y0 = -w / 2 - 1.0, y_toe - 1.0
    nx, ny = int((w + 2.0) / cell), int((DEPTH_M - y0) / cell)
    gx, gy = np.meshgrid(x0 + cell * np.arange(nx), y0 + cell * np.arange(ny))
    # the pile: up from the toe at the angle of repose, spreading sideways into the drive
    spread = np.maximum(np.abs(gx) - (w / 2 - 0.3), 0.0) * np.where(gy < 0, 1.0, 3.0)
    hm = np.clip(REPOSE * (gy - y_toe) - REPOSE * spread, 0.0, 0.92 * h_dp)
    hm = heightmap.add_cobbles(hm, x0, y0, cell, rng, 1200, (x0, -x0), (y_toe, 3.0), (0.04, 0.16)).astype(np.float64)
    slope = float(np.max(np.hypot(*np.gradient(hm, cell)))) * 1.2 + 0.1

    def surface(x, y):
        return float(heightmap.sample(hm, x0, y0, cell, x, y))

    # the sensor on a loader in the drive, aimed at the upper pile (the brow in the top of the frame)
    dist = rng.uniform(*distance)
    pos = np.array([rng.uniform(-0.6, 0.6), y_toe - dist, -rng.uniform(1.6, 2.4)])
    aim = np.array([0.0, 0.6, -0.62 * h_dp])
    fwd = (aim - pos) / np.linalg.norm(aim - pos)
    right = np.cross(fwd, [0.0, 0.0, -1.0])
    right /= np.linalg.norm(right)
    rot = np.column_stack([right, np.cross(fwd, right), fwd])
    # boulders on the pile's face, in the opening and on the cone in the drive
    solids = []
    want_mound = bool(rng.random() < 0.25) if mound is None else mound
    count = int(rng.integers(3, 7))
    for k in range(count + (1 if want_mound else 0)):
        is_mound = want_mound and k == count
        d = rng.uniform(0.35, 1.1) if not is_mound else rng.uniform(0.6, 0.9)
        for _ in range(200):
            c_xy = np.array([rng.uniform(-w / 2 + d / 2 + 0.1, w / 2 - d / 2 - 0.1), rng.uniform(y_toe + 0.6, 2.2)])
            if all(np.hypot(*(c_xy - s["centre"][:2])) > 0.55 * (d + s["d"]) for s in solids):
                break
        solids.append(solid(rng, c_xy, d, is_mound, surface))
    frame = _render(rng, hm, x0, y0, cell, slope, surface, pos, rot, solids, width, height, noise_scale, fov,
                    walls=_walls(w, h_dp, h_drive, rng))
    # the floor beyond the toe: heightfield returns on flat ground in front of the pile
    world = np.nan_to_num(frame.xyz.reshape(-1, 3)) @ rot.T + pos
    cls = frame.info["surface"].ravel()
    floor = (cls == 0) & (frame.instance.ravel() == 0) & np.isfinite(frame.xyz.reshape(-1, 3)).all(axis=1) \
        & (world[:, 1] < y_toe + 0.3) & (np.abs(world[:, 2]) < 0.05)
    cls[floor] = 4
    frame.info.update({"surface": cls.reshape(height, width), "family": "drawpoint", "drawpoint_width_m": w,
                       "drawpoint_height_m": h_dp, "mound": want_mound, "sensor_distance_m": float(dist)})
    return frame
