"""``tof/preprocess``: intensity filter, voxel grids and normals (McKinnon & Marshall sec. 3).

Points with intensity under ``min_intensity`` are dropped (stray and mixed returns
are weak). That threshold is in the paper's sensor's units (the SR4030's amplitude);
``intensity_rule`` says what happens with a sensor in other units:

* ``absolute``: the paper's filter as it stands, whatever the units;
* ``relative``: returns weaker than ``relative_min`` x the frame's median return are
  dropped (a tenth: an order of magnitude under the typical return of the pile);
* ``auto`` (default): the absolute filter, unless it would drop most of the frame —
  its median return under ``min_intensity``: the frame is then in other units (8-bit,
  normalised 0-1, another camera's amplitude) and the relative rule applies, with a
  note in the ``scenes`` table saying so. The filter removes weak stray returns, not the
  bulk of a pile.

A frame without intensity (the source's ``intensity_missing``) keeps every return.

Ours, on by default (``scatter_filter``): returns from no surface — dust, spray, lone
flying pixels — are dropped on an organized frame's pixel grid (``tof/scatter.py``): a
return needs ``min_surface_neighbours`` of its 8 neighbours at nearly its range. A
frame that loses more than a tenth of its returns so says how many in its notes.

A ``fine_voxel_m`` grid keeps voxel centroids; normals come from the
neighbours within ``normal_radius_m`` (Open3D PCA), points with fewer than
``min_neighbours`` lose their normal and are dropped, and normals are turned toward
the viewpoint (the sensor origin); a ``coarse_voxel_m`` grid then averages positions
and normals. Ours: a second set of normals from ``crease_radius_m`` (0.07 m), averaged
the same way, for ``tof/segment``'s cut at concave creases only — the paper's 0.1 m
neighbourhood spans both sides of the crease where two boulders meet and blurs a
20-degree crease below the 10-degree test (``tests/test_tof_crease_normals.py``).
Smaller is sharper but noisier: a PCA normal's noise grows as the range noise over
radius^2; at 0.05 m, frames with twice the SR4030's range noise grew false creases
that split boulders, at 0.07 m they did not (docs/quality.md, session 16). Far off the
same noise turns them anyway (an SR4030 at 7.5 m: 1.4 cm of noise over 3.2 cm pixels,
6 degrees): since 1.7, where the tilt the frame's measured noise predicts for a
``crease_radius_m`` normal (:func:`normal_noise_tilt_rad`) passes
``crease_noise_tilt_deg`` (5 deg), the crease normal is the ``normal_radius_m`` one. The k-d
tree of the coarse points is rebuilt where needed (it is cheap and not serialisable
state).

Ours, on by default (``rock_around``): the pile is found before its boulders. The rock
around it in a drawpoint or muck bay (side walls, roof, brow, a bench face) is found on
the coarse points by physics (``tof/pile.py``) and marked ``not_pile``, which the later
stages leave out; the scene's notes say how many points of which kind were found. The
physics is steepness against gravity's up, so a frame whose up the source estimated
from the points (``up_from = "points"``: no pose, up is the pile's mean surface normal,
tilted from gravity's by up to the angle of repose) is not searched, with a note saying
why (on a heap seen without a pose, its up tilted 13 degrees so, a flank read 53 degrees
from up in one frame and 70, a wall, in the same frame turned half a turn about x).

Adds, on dimension ``coarse``: ``cxyz`` (m), ``cnormal`` (unit), ``ccrease_normal``
(unit), ``cintensity``, ``not_pile`` (bool: the rock around the pile); and
``coarse_of_point`` (index of each loaded point's coarse voxel, -1 when dropped); and
the attribute ``pixel_pitch_rad`` (the angle between neighbouring pixels' rays, 0 for an
unorganized frame), which ``tof/shape`` uses too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from rockcat import state_attrs
from rockcat.errors import InputError
from rockcat.plugin import Stage, with_note
from rockcat.plugins.tof.neighbours import voxel_grid
from rockcat.plugins.tof.open3d_threads import open3d
from rockcat.plugins.tof.pile import pile_mask
from rockcat.plugins.tof.pixel_grid import pixel_pitch_rad, range_image
from rockcat.plugins.tof.scatter import MAX_INCIDENCE_DEG, relative_noise, surface_returns

SCATTER_NOTE_SHARE = 0.1  # a frame's notes name the returns from no surface when more than this share
                          # (stray returns and flying pixels at depth edges make 3-8 % of a clear frame)


@dataclass(frozen=True)
class PreprocessParams:
    """Pre-processing parameters (McKinnon & Marshall defaults)."""

    min_intensity: float = field(default=500.0, metadata={"help": "drop returns weaker than this (SR4030 amplitude units)"})
    intensity_rule: Literal["auto", "absolute", "relative"] = field(
        default="auto", metadata={"help": "absolute: min_intensity as is; relative: relative_min x the frame's "
                                          "median; auto: relative only when the median is under min_intensity"})
    relative_min: float = field(default=0.1, metadata={"help": "relative rule: fraction of the frame's median return"})
    fine_voxel_m: float = field(default=0.01, metadata={"help": "first voxel grid (m)"})
    normal_radius_m: float = field(default=0.1, metadata={"help": "neighbourhood for normals (m)"})
    min_neighbours: int = field(default=5, metadata={"help": "neighbours a point needs for a normal"})
    coarse_voxel_m: float = field(default=0.03, metadata={"help": "second voxel grid (m)"})
    crease_radius_m: float = field(default=0.07, metadata={"help": "neighbourhood for the crease normals of tof/segment's concave split (m; ours)"})
    crease_noise_tilt_deg: float = field(default=5.0, metadata={"help": "where the range noise would tilt a crease normal by more (deg, predicted from the frame's noise and pixel pitch), the crease normal is the normal_radius_m one (0: never; organized frames; ours)"})
    scatter_filter: bool = field(default=True, metadata={"help": "drop returns from no surface (dust, spray, flying pixels): fewer than min_surface_neighbours of the 8 neighbours within the slope and noise tolerance (tof/scatter.py; organized frames; ours)"})
    max_incidence_deg: float = field(default=MAX_INCIDENCE_DEG, metadata={"help": "the steepest incidence a surface keeps its returns at (deg): the scatter filter's slope tolerance, and how far apart the rock-around search links returns on a wall seen along its length"})
    min_surface_neighbours: int = field(default=1, metadata={"help": "scatter filter: neighbours on the same surface a return needs (1: a lone return is dropped, a flying pixel along a depth edge kept)"})
    rock_around: bool = field(default=True, metadata={"help": "find the rock around the pile (walls, roof, brow: tof/pile.py) before any boulder; no seed, candidate or boulder there (ours)"})


def normal_noise_tilt_rad(range_m: np.ndarray, noise_rel: float, pitch_rad: float, radius_m: float) -> np.ndarray:
    """Return the tilt (radians, one sigma) that range noise gives a PCA normal fitted over
    ``radius_m`` at ``range_m`` (m) on a frame with range noise ``noise_rel`` x range and
    neighbouring rays ``pitch_rad`` apart: a plane fitted to the N = pi R^2 / s^2 returns of
    a disc of radius R, s = range x pitch apart, each off by sigma = noise_rel x range,
    tilts by about 2 sigma / (R sqrt(N)) = 2 sigma s / (sqrt(pi) R^2)."""
    r = np.asarray(range_m, float)
    return 2.0 * noise_rel * pitch_rad * r**2 / (np.sqrt(np.pi) * radius_m**2)


def normals_toward(points: np.ndarray, radius: float, viewpoint: np.ndarray) -> np.ndarray:
    """Return unit normals (Open3D PCA over neighbours within ``radius``), oriented toward
    ``viewpoint``."""
    o3d = open3d()

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamRadius(radius))
    pc.orient_normals_towards_camera_location(viewpoint.astype(np.float64))
    return np.asarray(pc.normals)


def intensity_threshold(intensity: np.ndarray, p: PreprocessParams) -> tuple[float, str | None]:
    """Return the intensity under which returns are dropped (the frame's units) and,
    when the relative rule was chosen automatically, a note saying why."""
    median = float(np.median(intensity)) if intensity.size else 0.0
    if p.intensity_rule == "absolute" or (p.intensity_rule == "auto" and median >= p.min_intensity):
        return p.min_intensity, None
    threshold = p.relative_min * median
    if p.intensity_rule == "relative":
        return threshold, None
    return threshold, (f"intensity: median return {median:.4g} is under the SR4030-unit filter "
                       f"{p.min_intensity:g}, so the frame is in other units: kept returns >= "
                       f"{p.relative_min:g} x median = {threshold:.4g}")


def run(state: xr.Dataset, p: PreprocessParams) -> xr.Dataset:
    xyz = state["xyz"].values.astype(np.float64)
    missing = bool(state.attrs.get("intensity_missing"))  # the source's note says so
    threshold, note = (-np.inf, None) if missing else intensity_threshold(state["intensity"].values, p)
    keep = np.ones(len(xyz), bool) if missing else state["intensity"].values >= threshold
    raw, width, height = state["raw_index"].values, int(state.attrs["width"]), int(state.attrs["height"])
    pitch = pixel_pitch_rad(xyz, raw, width, height)  # measured once: tof/shape reads it too
    noise_rel = 0.0  # the frame's range noise over range, read off the pixel grid
    if p.scatter_filter:
        surface, fig = surface_returns(xyz, raw, width, height, p.max_incidence_deg, p.min_surface_neighbours, pitch)
        noise_rel = fig["noise_rel"]
        if (~surface).mean() > SCATTER_NOTE_SHARE:
            state = with_note(state, f"scatter: {int((~surface).sum())} of {len(xyz)} returns lie on no surface "
                                     f"(dust, spray or flying pixels: fewer than {p.min_surface_neighbours} of 8 "
                                     f"neighbours within {1000 * fig['tolerance_per_m']:.0f} mm per m of range): dropped")
        keep &= surface
    if keep.sum() < p.min_neighbours:
        why = ""
        if not missing:
            top = float(np.nanmax(state["intensity"].values)) if state.sizes.get("point", 0) else float("nan")
            why = (f" at intensity >= {threshold:g} (brightest {top:g}, intensity_rule {p.intensity_rule}); "
                   f"see [tof.preprocess] min_intensity and intensity_rule")
        raise InputError(state.attrs.get("source_path", state.attrs.get("scene_id", "?")),
                         f"fewer than {p.min_neighbours} points{why}")
    if note:
        state = with_note(state, note)
    idx = np.flatnonzero(keep)
    fine, fine_of, (fint,) = voxel_grid(xyz[idx], p.fine_voxel_m, state["intensity"].values[idx].astype(np.float64))
    # at least min_neighbours within the radius (the point itself included, as in Open3D's
    # search): the min_neighbours-th nearest lies within it
    kth, _ = cKDTree(fine).query(fine, k=[p.min_neighbours], distance_upper_bound=p.normal_radius_m)
    ok = np.isfinite(kth[:, 0])
    normals = normals_toward(fine, p.normal_radius_m, np.zeros(3))
    fine_keep = np.flatnonzero(ok)
    remap = -np.ones(len(fine), np.int64)
    remap[fine_keep] = np.arange(fine_keep.size)
    sharp = normals_toward(fine, p.crease_radius_m, np.zeros(3))
    if p.crease_noise_tilt_deg > 0 and pitch > 0:
        if not p.scatter_filter:
            noise_rel = relative_noise(range_image(xyz, raw, width, height))
        tilt = normal_noise_tilt_rad(np.linalg.norm(fine, axis=1), noise_rel, pitch, p.crease_radius_m)
        noisy = tilt > np.radians(p.crease_noise_tilt_deg)
        sharp[noisy] = normals[noisy]
    coarse, coarse_of_fine, (cn, ci, cs) = voxel_grid(fine[fine_keep], p.coarse_voxel_m, normals[fine_keep],
                                                      fint[fine_keep], sharp[fine_keep])
    cn /= np.maximum(np.linalg.norm(cn, axis=1, keepdims=True), 1e-12)
    cs /= np.maximum(np.linalg.norm(cs, axis=1, keepdims=True), 1e-12)
    coarse_of_point = -np.ones(len(xyz), np.int64)
    fi = remap[fine_of]
    good = fi >= 0
    coarse_of_point[idx[good]] = coarse_of_fine[fi[good]]
    not_pile = np.zeros(len(coarse), bool)
    if p.rock_around and state.attrs.get("up_from") == "points":
        state = with_note(state, "pile: the rock around it is not searched for: without a pose, up is the normal of "
                                 "the pile's mean surface, not gravity's, and a wall's steepness cannot be told "
                                 "(capture.json sensor_to_world and world_up give it)")
    elif p.rock_around:
        up = state_attrs.up(state) if "up" in state.attrs else -coarse.mean(axis=0)
        grazing = pitch / np.cos(np.radians(p.max_incidence_deg))  # return spacing per metre at that incidence
        not_pile, found = pile_mask(coarse, up, grazing)
        if found:
            state = with_note(state, found)
    return state.assign(
        cxyz=(("coarse", "xyz"), coarse.astype(np.float32), {"units": "m"}),
        cnormal=(("coarse", "xyz"), cn.astype(np.float32)),
        ccrease_normal=(("coarse", "xyz"), cs.astype(np.float32)),
        cintensity=(("coarse",), ci.astype(np.float32)),
        not_pile=(("coarse",), not_pile, {"description": "the rock around the pile: walls, roof, brow"}),
        coarse_of_point=(("point",), coarse_of_point.astype(np.int32)),
    ).assign_attrs(coarse_voxel_m=p.coarse_voxel_m, pixel_pitch_rad=pitch)


STAGE = Stage(name="mm-preprocess", slot="tof/preprocess", version="1.7", params=PreprocessParams, run=run,
              doc="intensity filter (500, or relative for other units), returns from no surface dropped, 1 cm voxels, normals (0.1 m, >= 5 neighbours, toward the sensor; 0.07 m crease normals), 3 cm voxels, the rock around the pile",
              requires=("xyz", "intensity", "raw_index", "attrs.width", "attrs.height"),
              uses=("attrs.intensity_missing", "attrs.up", "attrs.up_from"),
              provides=("cxyz", "cnormal", "ccrease_normal", "cintensity", "not_pile", "coarse_of_point",
                        "attrs.coarse_voxel_m", "attrs.pixel_pitch_rad"))
