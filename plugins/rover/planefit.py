"""``rover/plane-fit``: targeted ground planes under large objects and shadows (Di et al. sec. 2.3).

For each large object and shadow: its bounding rectangle expanded to twice its width
and height; least squares Z = A X + B Y + C over the valid XYZ points inside; three
refits on the points under the plane; pixels more than ``min_height_m`` above it
(perpendicular distance, eq. 4) are large-rock pixels. Connected components that
touch the object's own rectangle become large-rock candidates (components that only
appear at the edge of the expanded rectangle belong to neighbouring terrain). Scenes
without XYZ pass through unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi

from rockcat.plugin import Stage
from rockcat.plugins.rover.ground import expanded_rect, fit_ground, height_above
from rockcat.plugins.rover.regions import relabel_sequential


@dataclass(frozen=True)
class PlaneFitParams:
    """Targeted plane-fit parameters (Di et al. defaults)."""

    expand: float = field(default=2.0, metadata={"help": "rectangle growth factor (x width and height)"})
    refits: int = field(default=3, metadata={"help": "refits using only points under the plane"})
    min_height_m: float = field(default=0.02, metadata={"help": "large-rock pixel: height above the plane (m)"})
    min_points: int = field(default=30, metadata={"help": "valid XYZ points needed for a fit"})
    min_component_px: int = field(default=20, metadata={"help": "smallest large-rock component kept (px)"})


def run(state: xr.Dataset, p: PlaneFitParams) -> xr.Dataset:
    """Add ``large_cand`` (int32 labels 1..k) and ``height_m`` (float32, height above the
    local plane in metres where a plane was fitted, NaN elsewhere)."""
    shape = state["segments"].shape
    if "xyz" not in state:
        return state.assign(
            large_cand=(("y", "x"), np.zeros(shape, np.int32)),
            height_m=(("y", "x"), np.full(shape, np.nan, np.float32)),
        )
    xyz = state["xyz"].values
    objs = state["pf_objects"].values
    excluded = state["sky"].values
    rock_px = np.zeros(shape, bool)
    height = np.full(shape, np.nan, np.float32)
    seeds = np.zeros(shape, bool)
    for k, sl in enumerate(ndi.find_objects(objs), start=1):
        if sl is None:
            continue
        big = expanded_rect(sl, shape, p.expand)
        pts = xyz[big].reshape(-1, 3)
        coef = fit_ground(pts, p.refits, p.min_points)
        if coef is None:
            continue
        h = height_above(xyz[big], coef).astype(np.float32)
        hv = height[big]
        height[big] = np.where(np.isnan(hv) | (h > hv), h, hv)
        rock_px[big] |= (h > p.min_height_m) & ~excluded[big]
        seeds[sl] |= objs[sl] == k
    lab, _ = ndi.label(rock_px, structure=np.ones((3, 3)))
    sizes = np.bincount(lab.ravel())
    touching = np.unique(lab[seeds & (lab > 0)])
    keep = np.zeros(sizes.size, bool)
    keep[touching] = True
    keep &= sizes >= p.min_component_px
    keep[0] = False
    large = relabel_sequential(np.where(keep[lab], lab, 0).astype(np.int32))
    return state.assign(
        large_cand=(("y", "x"), large, {"description": "large-rock candidates (range based)"}),
        height_m=(("y", "x"), height, {"units": "m", "description": "height above the local ground plane"}),
    )


STAGE = Stage(
    name="di-plane-fit",
    slot="rover/plane-fit",
    version="1.0",
    params=PlaneFitParams,
    run=run,
    doc="targeted ground plane fit with refits under the plane; >2 cm above = rock",
)
