"""The border of a TOF frame: where a candidate or a boulder meets the edge of the view.

An organized frame's border is its outer pixels; an unorganized frame's is the
rectangle of its points' view directions (``view_border``).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from rockcat.plugins.tof.axes import forward_axis


def frame_border(state: xr.Dataset, margin_px: int = 1) -> np.ndarray:
    """Return, per coarse point, whether one of its loaded points lies within
    ``margin_px`` pixels of the frame's border: of the organized frame's outer pixels,
    or for an unorganized frame (height 1) of the field of view's rectangle, taken from
    the points' view directions (see ``view_border``)."""
    border = np.zeros(state.sizes["coarse"], bool)
    if "coarse_of_point" not in state:
        return border
    cop = state["coarse_of_point"].values
    width, height = int(state.attrs.get("width", 0)), int(state.attrs.get("height", 1))
    if height > 1 and "raw_index" in state:
        raw = state["raw_index"].values
        row, col = raw // width, raw % width
        edge = (row <= margin_px) | (row >= height - 1 - margin_px) | (col <= margin_px) | (col >= width - 1 - margin_px)
    elif "xyz" in state:
        edge = view_border(state["xyz"].values.astype(np.float64), margin_px)
    else:
        return border
    border[cop[edge & (cop >= 0)]] = True
    return border


def view_border(xyz: np.ndarray, margin_px: int = 1, min_span: float = 0.5) -> np.ndarray:
    """Return, per point (sensor frame, m), whether it lies within ``margin_px`` + 1
    pixel pitches of an edge of the field of view: the rectangle of the points' image
    coordinates x/z, y/z (the sensor looking along +z, or -z; y/x, z/x along +x: see
    ``axes.forward_axis``), the pitch their median
    spacing. An edge counts only where its points span ``min_span`` of the other
    axis: returns reaching the top of the view only at a pile's crest (sky above) do
    not make the crest a border."""
    edge = np.zeros(len(xyz), bool)
    if len(xyz) < 10:
        return edge
    k, sign = forward_axis(xyz)
    depth = xyz[:, k] * sign
    front = depth > 1e-6
    if front.sum() < 10:
        return edge
    uv = xyz[front][:, [a for a in range(3) if a != k]] / depth[front, None]
    pitch = float(np.median(cKDTree(uv).query(uv, k=2)[0][:, 1]))
    tol = (margin_px + 1) * pitch
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    near = np.zeros(len(uv), bool)
    for axis in (0, 1):
        other = 1 - axis
        for band in (uv[:, axis] <= lo[axis] + tol, uv[:, axis] >= hi[axis] - tol):
            if band.any() and np.ptp(uv[band, other]) >= min_span * (hi[other] - lo[other]):
                near |= band
    edge[np.flatnonzero(front)[near]] = True
    return edge
