"""``rover/shape``: per-rock shape and size (Di et al. sec. 2.5).

Image measures for every rock: area, bounding box, centroid, the boundary polygon
(outer contour at the half-pixel level, at most ``max_vertices`` vertices), the
Fitzgibbon ellipse (centre, semi-axes, orientation), angularity and circularity.
Metric measures with XYZ (points of the footprint, in the XYZ frame, Z down):

* ``x_m, y_m, z_m`` — median of the rock's points; ``range_m`` — its distance from
  the camera centre.
* ``width_m`` — horizontal extent across the line of sight: the points projected on
  the horizontal direction perpendicular to the camera-to-rock azimuth, 99.5th minus
  0.5th percentile (``extent_trim_pct``).
* ``length_m`` — the same along the line of sight (visible part only).
* ``height_m`` — the 98th percentile of the points' perpendicular heights above the
  rock's local ground plane (fitted in the merge stage).
* ``diameter_m`` = ``width_m``: from one viewpoint the across-track extent is the
  least biased planimetric size, so it is the size used for size-frequency work.

``at_image_border`` — the footprint touches the image border: the rock continues out
of view, and its sizes are those of its visible part.

A ``margin`` rock (no stereo range: merge method ``margin``) is measured the same way
from its footprint cast through the camera model on the silhouette plane standing on
its local ground (``margin.silhouette_points``).

Horizontal means level: with the rover-to-site rotation in the label, points are
rotated to the local-level frame first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi
from skimage import measure

from rockcat import state_attrs
from rockcat.plugin import Stage
from rockcat.plugins.rover.ellipse import fit_ellipse
from rockcat.plugins.rover.ground import height_above
from rockcat.plugins.rover.margin import silhouette_points


@dataclass(frozen=True)
class ShapeParams:
    """Shape-analysis options."""

    max_vertices: int = field(default=256, metadata={"help": "boundary polygon vertices kept at most"})
    extent_trim_pct: float = field(default=0.5, metadata={"help": "width and length: percent of the points trimmed at each end"})
    height_pct: float = field(default=98.0, metadata={"help": "height: this percentile of the points' heights above the ground"})


def _boundary(mask: np.ndarray, max_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    padded = np.pad(mask, 1).astype(np.float32)
    contours = measure.find_contours(padded, 0.5)
    if not contours:
        return np.zeros(0, np.float32), np.zeros(0, np.float32)
    c = max(contours, key=len) - 1.0
    if len(c) > max_vertices:
        idx = np.linspace(0, len(c) - 1, max_vertices).round().astype(int)
        c = c[idx]
    return c[:, 0].astype(np.float32), c[:, 1].astype(np.float32)


def run(state: xr.Dataset, p: ShapeParams) -> xr.Dataset:
    """Add per-rock catalogue columns on dimension ``rock`` (see the module docstring)."""
    rocks = state["rocks"].values
    n = int(rocks.max())
    xyz = state["xyz"].values if "xyz" in state else None
    model = state_attrs.camera(state)
    level = state_attrs.to_level(state) if "to_level" in state.attrs else np.eye(3)
    centre = np.asarray(model.c) if model else np.zeros(3)
    planes = state["plane"].values if "plane" in state else np.full((n, 3), np.nan)
    methods = state["method"].values if "method" in state else np.full(n, "", object)
    cols: dict[str, list] = {k: [] for k in (
        "bbox_row_min", "bbox_col_min", "bbox_row_max", "bbox_col_max", "area_px", "centroid_row",
        "centroid_col", "boundary_rows", "boundary_cols", "at_image_border", "ellipse_row", "ellipse_col", "ellipse_a_px",
        "ellipse_b_px", "ellipse_theta_deg", "angularity", "circularity", "x_m", "y_m", "z_m",
        "width_m", "length_m", "height_m", "width_height_ratio", "diameter_m")}
    nan = float("nan")
    for k, sl in enumerate(ndi.find_objects(rocks, max_label=n), start=1):
        mask = rocks[sl] == k
        rr, cc = np.nonzero(mask)
        cols["bbox_row_min"].append(sl[0].start)
        cols["bbox_col_min"].append(sl[1].start)
        cols["bbox_row_max"].append(sl[0].stop - 1)
        cols["bbox_col_max"].append(sl[1].stop - 1)
        cols["area_px"].append(int(mask.sum()))
        cols["centroid_row"].append(float(rr.mean() + sl[0].start))
        cols["centroid_col"].append(float(cc.mean() + sl[1].start))
        br, bc = _boundary(mask, p.max_vertices)
        br += sl[0].start
        bc += sl[1].start
        cols["boundary_rows"].append(br)
        cols["boundary_cols"].append(bc)
        cols["at_image_border"].append(sl[0].start == 0 or sl[1].start == 0 or sl[0].stop == rocks.shape[0]
                                       or sl[1].stop == rocks.shape[1])
        e = fit_ellipse(bc, br) if br.size >= 6 else None
        cols["ellipse_row"].append(e.y0 if e else nan)
        cols["ellipse_col"].append(e.x0 if e else nan)
        cols["ellipse_a_px"].append(e.a if e else nan)
        cols["ellipse_b_px"].append(e.b if e else nan)
        cols["ellipse_theta_deg"].append(e.theta_deg if e else nan)
        cols["angularity"].append(e.angularity if e else nan)
        cols["circularity"].append(e.eccentricity if e else nan)
        metric = [nan] * 8
        if xyz is not None:
            if methods[k - 1] == "margin" and model is not None:  # no range: cast through the camera model
                pts = silhouette_points(rr + sl[0].start, cc + sl[1].start, model, planes[k - 1])
            else:
                pts = xyz[sl][mask]
            pts = pts[np.isfinite(pts).all(axis=1)]
            if len(pts) >= 3:
                med = np.median(pts, axis=0)
                lev = (pts - centre) @ level.T
                los = np.median(lev, axis=0)
                az = np.arctan2(los[1], los[0])
                across = lev[:, 0] * -np.sin(az) + lev[:, 1] * np.cos(az)
                along = lev[:, 0] * np.cos(az) + lev[:, 1] * np.sin(az)
                lo, hi = p.extent_trim_pct, 100.0 - p.extent_trim_pct
                width = float(np.percentile(across, hi) - np.percentile(across, lo))
                length = float(np.percentile(along, hi) - np.percentile(along, lo))
                height = nan
                if np.all(np.isfinite(planes[k - 1])):
                    height = float(np.percentile(height_above(pts, planes[k - 1]), p.height_pct))
                ratio = width / height if height and height > 0 else nan
                metric = [float(med[0]), float(med[1]), float(med[2]), width, length, height, ratio, width]
        for name, v in zip(("x_m", "y_m", "z_m", "width_m", "length_m", "height_m", "width_height_ratio", "diameter_m"), metric):
            cols[name].append(v)
    out = {}
    for name, vals in cols.items():
        arr = np.empty(n, dtype=object) if name.startswith("boundary") else np.asarray(vals)
        if name.startswith("boundary"):
            arr[:] = vals if n else []
        out[name] = (("rock",), arr)
    return state.assign(out).assign_attrs(frame=state["xyz"].attrs.get("frame", "ROVER_FRAME") if xyz is not None else "")


STAGE = Stage(
    name="di-shape",
    slot="rover/shape",
    version="1.2",
    params=ShapeParams,
    run=run,
    doc="Fitzgibbon ellipse (angularity, eccentricity), footprint polygon, metric width/height",
    requires=("rocks",),
    uses=("xyz", "plane", "method", "attrs.camera", "attrs.to_level"),
    provides=("area_px", "bbox_row_min", "bbox_col_min", "bbox_row_max", "bbox_col_max", "centroid_row",
              "centroid_col", "boundary_rows", "boundary_cols", "at_image_border", "ellipse_row", "ellipse_col",
              "ellipse_a_px", "ellipse_b_px", "ellipse_theta_deg", "angularity", "circularity", "x_m", "y_m", "z_m",
              "width_m", "height_m", "length_m", "width_height_ratio", "diameter_m", "attrs.frame")
)
