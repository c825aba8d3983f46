"""``rover/merge``: combine small and large candidates and test them (Di et al. sec. 2.4).

Where a small (image) candidate overlaps a large (range-based) one the range-based
one wins (Gor et al.). With XYZ, every rock then gets its own local ground plane
(its rectangle expanded twice, refitted under the plane) and is dropped when its
centroid is more than ``max_range_m`` from the camera centre (CAHV C, same frame as
the XYZ) or the height difference inside it (98th minus 2nd percentile of its
points' heights above that plane) is under ``min_relief_m``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi

from rockcat.plugin import Stage
from rockcat.plugins.rover.ground import expanded_rect, fit_ground, height_above


@dataclass(frozen=True)
class MergeParams:
    """Candidate tests (Di et al. defaults)."""

    max_range_m: float = field(default=30.0, metadata={"help": "drop rocks farther from the camera (m)"})
    min_relief_m: float = field(default=0.05, metadata={"help": "drop rocks with a smaller height difference (m)"})
    expand: float = field(default=2.0, metadata={"help": "rectangle growth factor for a rock's ground plane"})
    refits: int = field(default=3, metadata={"help": "ground refits under the plane"})
    min_points: int = field(default=10, metadata={"help": "valid XYZ points a rock needs"})


def run(state: xr.Dataset, p: MergeParams) -> xr.Dataset:
    """Add ``rocks`` (int32 labels 1..k) and per-rock ``method``, ``relief_m``,
    ``range_m`` and ``plane`` (A, B, C of the rock's local ground) on dimension ``rock``."""
    large = state["large_cand"].values
    small = state["small_cand"].values
    shape = large.shape
    overlap_ids = np.unique(small[(large > 0) & (small > 0)])
    small_kept = np.where(np.isin(small, overlap_ids), 0, small)
    n_large = int(large.max())
    combined = np.where(large > 0, large, np.where(small_kept > 0, small_kept + n_large, 0)).astype(np.int32)
    has_xyz = "xyz" in state
    xyz = state["xyz"].values if has_xyz else None
    centre = np.asarray(json.loads(state.attrs["camera"])["c"]) if "camera" in state.attrs else np.zeros(3)
    keep_ids, methods, reliefs, ranges, planes = [], [], [], [], []
    for k, sl in enumerate(ndi.find_objects(combined), start=1):
        if sl is None:
            continue
        method = "large" if k <= n_large else "small"
        if not has_xyz:
            keep_ids.append(k)
            methods.append(method)
            reliefs.append(np.nan)
            ranges.append(np.nan)
            planes.append((np.nan,) * 3)
            continue
        mask = combined[sl] == k
        pts = xyz[sl][mask]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < p.min_points:
            continue
        rng = float(np.linalg.norm(np.median(pts, axis=0) - centre))
        if rng > p.max_range_m:
            continue
        big = expanded_rect(sl, shape, p.expand)
        coef = fit_ground(xyz[big].reshape(-1, 3), p.refits, p.min_points)
        if coef is None:
            continue
        h = height_above(pts, coef)
        relief = float(np.percentile(h, 98) - np.percentile(h, 2))
        if relief < p.min_relief_m:
            continue
        keep_ids.append(k)
        methods.append(method)
        reliefs.append(relief)
        ranges.append(rng)
        planes.append(tuple(map(float, coef)))
    lut = np.zeros(int(combined.max()) + 1, np.int32)
    lut[np.asarray(keep_ids, int)] = np.arange(1, len(keep_ids) + 1, dtype=np.int32)
    rocks = lut[combined]
    # keep the per-rock order equal to the label order
    return state.assign(
        rocks=(("y", "x"), rocks, {"description": "final rock labels"}),
        method=(("rock",), np.asarray(methods, dtype=object)),
        relief_m=(("rock",), np.asarray(reliefs, float), {"units": "m"}),
        range_m=(("rock",), np.asarray(ranges, float), {"units": "m"}),
        plane=(("rock", "abc"), np.asarray(planes, float).reshape(-1, 3)),
    )


STAGE = Stage(
    name="di-merge",
    slot="rover/merge",
    version="1.0",
    params=MergeParams,
    run=run,
    doc="combine candidates (range-based wins), drop > 30 m or < 5 cm relief",
)
