"""What an underground capture has and a clean render lacks: wet rock, dust, multipath.

Applied to a rendered frame (any pile) after the ray cast, with its own random stream,
so the frame underneath is the same with and without them:

* ``wet``: dark wet patches on the pile and its boulders (water on broken rock, from
  dust suppression sprays or seepage). Their reflectivity drops to ``WET_DARKENING`` of
  the dry rock's, so the amplitude drops with it and the range noise rises: a TOF
  camera's range noise goes as 1 / sqrt(amplitude) when shot noise dominates, so a
  pixel darkened by f has its noise multiplied by 1 / sqrt(f).
* ``dust``: one or two clouds of airborne dust between the sensor and the pile (after
  a blast or while mucking). Inside a cloud some rays return from the dust itself, at
  the cloud's range, bright because it is near; some return nothing (the beam is
  scattered away: a dropout). Dust returns are no rock: the truth drops them from every
  boulder.
* ``multipath``: light bounced off a wall before it reaches the pile travels farther, so
  the range of the pile and boulders beside a wall reads long, by up to a few
  centimetres, fading over half a metre from the wall (the concave corner where a
  drawpoint's pile meets its side walls).
* ``machine``: the loader's bucket in the bottom of the view, a steel box of
  ``BUCKET_M`` a little ahead of and below the sensor that carries it; its returns are
  surface class 5 (``machine``) in the truth, no pile and no boulder.

Mixed pixels at depth edges and stray returns are in every render already
(``tof._render``).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from rockcat.synth.tof import FOV_DEG, TofFrame, pixel_rays, range_noise_m

EFFECTS = ("wet", "dust", "multipath", "machine")
MACHINE = 5  # the truth's surface class of a machine part (tof_drawpoint.SURFACES)
BUCKET_M = (2.4, 0.9, 0.7)  # a loader bucket's width, depth and height (m)
BUCKET_AHEAD_M = (1.3, 2.0)  # its centre ahead of the sensor, horizontally (m) ...
BUCKET_BELOW_M = (0.35, 0.8)  # ... and its top below the sensor (m)
WET_DARKENING = (0.25, 0.5)  # a wet patch's reflectivity over the dry rock's
WET_SHARE = (0.1, 0.25)  # share of the pile's pixels that are wet
DUST_RANGE_M = (0.8, 2.5)  # a cloud's distance from the sensor (m)
DUST_RETURN = (0.05, 0.25)  # chance that a ray through a cloud's core returns from the dust
DUST_REFLECTIVITY = (0.02, 0.08)  # of the dust, as seen by the sensor (rock = 1)
MULTIPATH_M = (0.02, 0.05)  # the range bias beside a wall (m) ...
MULTIPATH_FADE_M = 0.5  # ... fading with the distance from it (m)


def parse_effects(text: str) -> tuple[str, ...]:
    """Return the effects named by ``text``: ``none`` (or empty), ``all``, or names from
    ``EFFECTS`` joined by commas; ValueError names any unknown one."""
    if text in ("none", ""):
        return ()
    if text == "all":
        return EFFECTS
    return _known(tuple(t.strip() for t in text.split(",")))


def _known(effects: tuple[str, ...]) -> tuple[str, ...]:
    """Return ``effects``, or raise ValueError naming those not in ``EFFECTS``."""
    bad = [e for e in effects if e not in EFFECTS]
    if bad:
        raise ValueError(f"unknown effect(s) {', '.join(bad)}: use none, all or {','.join(EFFECTS)}")
    return effects


def apply_site_effects(frame: TofFrame, effects: tuple[str, ...], seed: int, noise_scale: float = 1.0,
                       dust_return: tuple[float, float] = DUST_RETURN) -> TofFrame:
    """Return ``frame`` with ``effects`` (names in ``EFFECTS``) applied in place, its truth
    updated (dust returns and dropouts belong to no boulder and no surface), and
    ``info["site_effects"]`` recording what was done; ``dust_return``: the range of the
    chance that a ray through a cloud's core returns from the dust."""
    _known(effects)
    rng = np.random.default_rng(70_000 + seed)
    h, w = frame.intensity.shape
    xyz = frame.xyz.astype(np.float64)
    rng_m = np.linalg.norm(xyz, axis=2)  # NaN where no return
    r_seen = rng_m.copy()
    dirs = pixel_rays(w, h, frame.info.get("fov_deg", FOV_DEG))  # every renderer's points lie along these rays
    inten = frame.intensity.astype(np.float64)
    surface = frame.info.get("surface", np.zeros((h, w), np.int8))
    inst = frame.instance
    # pile and boulder returns: no wall, no mixed or stray pixel (those carry instance 0 and
    # surface 0 too, but lie off the pile's surface: their range is not the pile's)
    pile = np.isfinite(rng_m) & (surface == 0)
    record: dict[str, object] = {}
    if "multipath" in effects:
        wall = np.isfinite(rng_m) & (surface > 0)
        if wall.any() and pile.any():
            d, _ = cKDTree(xyz[wall]).query(xyz[pile], k=1)
            amp = rng.uniform(*MULTIPATH_M)
            bias = np.zeros((h, w))
            bias[pile] = amp * np.exp(-d / MULTIPATH_FADE_M)
            rng_m = rng_m + bias
            record["multipath_m"] = round(float(amp), 4)
    if "wet" in effects:
        field = ndimage.gaussian_filter(rng.normal(size=(h, w)), sigma=max(w / 30.0, 2.0))
        share = rng.uniform(*WET_SHARE)
        wet = pile & (field > np.quantile(field[pile], 1 - share)) if pile.any() else pile
        f = rng.uniform(*WET_DARKENING)
        inten = np.where(wet, inten * f, inten)
        extra = noise_scale * range_noise_m(np.nan_to_num(rng_m)) * np.sqrt(1.0 / f - 1.0)
        rng_m = np.where(wet, rng_m + rng.normal(size=(h, w)) * extra, rng_m)
        record.update(wet_share=round(float(wet.mean()), 4), wet_darkening=round(float(f), 3))
    if "machine" in effects:
        t_box, n_box, at = _bucket(frame.sensor_to_world, dirs.reshape(-1, 3), rng)
        t_box, n_box = t_box.reshape(h, w), n_box.reshape(h, w, 3)
        seen = t_box < np.nan_to_num(rng_m, nan=np.inf)
        cosi = np.abs(np.sum(n_box * dirs, axis=2))
        refl = rng.uniform(0.6, 1.2)
        t_seen = np.where(seen, t_box, 1.0)
        r_box = t_seen + rng.normal(size=(h, w)) * (noise_scale * range_noise_m(t_seen))
        rng_m = np.where(seen, r_box, rng_m)
        inten = np.where(seen, 1.0e5 * refl * np.clip(cosi, 0.05, 1) / np.maximum(t_seen, 0.3) ** 2, inten)
        inst = np.where(seen, 0, inst)
        surface = np.where(seen, MACHINE, surface)
        record.update(bucket_ahead_m=round(at[0], 2), bucket_below_m=round(at[1], 2), machine_pixels=int(seen.sum()))
    dust = np.zeros((h, w), bool)
    dropout = np.zeros((h, w), bool)
    if "dust" in effects:
        yy, xx = np.mgrid[0:h, 0:w]
        clouds = []
        for _ in range(int(rng.integers(1, 3))):
            cy, cx = rng.uniform(0.15, 0.7) * h, rng.uniform(0.1, 0.9) * w
            radius = rng.uniform(0.15, 0.3) * w
            core = rng.uniform(*dust_return)
            at = rng.uniform(*DUST_RANGE_M)
            p = core * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / radius**2)
            hit = rng.random((h, w)) < p
            lost = ~hit & (rng.random((h, w)) < 0.5 * p)
            r_dust = at + rng.normal(scale=0.25, size=(h, w))
            r_dust = np.maximum(r_dust, 0.3)
            nearer = hit & ~(rng_m < r_dust)  # a ray already stopped nearer is not reached by this cloud
            rng_m = np.where(nearer, r_dust, rng_m)
            inten = np.where(nearer, 1.0e5 * rng.uniform(*DUST_REFLECTIVITY, size=(h, w)) / r_dust**2, inten)
            dust |= nearer
            dropout |= lost & ~nearer
            clouds.append({"range_m": round(float(at), 2), "core_return": round(float(core), 3)})
        dropout &= ~dust & np.isfinite(r_seen)  # a ray that had no return cannot lose it
        rng_m = np.where(dropout, np.nan, rng_m)
        inten = np.where(dropout, 0.0, inten)
        record.update(dust_clouds=clouds, dust_returns=int(dust.sum()), dropouts=int(dropout.sum()))
    gone = dust | dropout
    moved = np.isfinite(rng_m) & ~(rng_m == r_seen)  # the rest keep their points bit for bit
    frame.xyz = np.where(moved[..., None], dirs * rng_m[..., None], np.where(dropout[..., None], np.nan, xyz))
    frame.xyz = frame.xyz.astype(np.float32)
    frame.intensity = np.where(np.isfinite(rng_m), inten, 0.0).astype(np.float32)
    frame.instance = np.where(gone, 0, inst).astype(frame.instance.dtype)
    frame.info["surface"] = np.where(gone, 0, surface).astype(np.int8)
    flat = frame.instance.ravel()
    for b in frame.boulders:
        idx = np.flatnonzero(flat == b["id"])
        b["point_indices"], b["visible_points"] = idx.tolist(), int(idx.size)
    frame.info["site_effects"] = {"effects": list(effects), **record}
    return frame



def _bucket(sensor_to_world: np.ndarray, dirs: np.ndarray, rng) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Return (each ray's distance to the loader's bucket, inf where it misses; the face
    normal hit, in the sensor frame; (how far ahead, how far below the sensor it is, m))
    for a box of ``BUCKET_M`` set square to the sensor's heading (world Z down)."""
    rot, pos = sensor_to_world[:3, :3], sensor_to_world[:3, 3]
    ahead, below = rng.uniform(*BUCKET_AHEAD_M), rng.uniform(*BUCKET_BELOW_M)
    fwd = rot[:, 2].copy()
    fwd[2] = 0.0
    fwd /= np.linalg.norm(fwd)
    axes = np.column_stack([np.cross(fwd, [0.0, 0.0, -1.0]), fwd, [0.0, 0.0, 1.0]])  # across, ahead, down
    half = np.asarray(BUCKET_M) / 2
    centre = pos + ahead * fwd + np.array([0.0, 0.0, below + half[2]])
    o = (pos - centre) @ axes  # the sensor in the box's frame
    d = (dirs @ rot.T) @ axes  # the rays in the box's frame
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-half - o) / d, (half - o) / d
    near, far = np.minimum(t1, t2), np.maximum(t1, t2)
    t_in, t_out = np.nanmax(near, axis=1), np.nanmin(far, axis=1)
    hit = (t_in <= t_out) & (t_in > 0)
    face = np.nanargmax(near, axis=1)
    n_box = np.zeros_like(d)
    n_box[np.arange(len(d)), face] = -np.sign(d[np.arange(len(d)), face])
    n_sensor = (n_box @ axes.T) @ rot  # box frame -> world -> sensor
    return np.where(hit, t_in, np.inf), n_sensor, (float(ahead), float(below))
