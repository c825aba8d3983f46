"""The ground a scene covers: its imaged area and its cells in the site frame.

The imaged area (``scenes.imaged_area_m2``) is the ground covered by valid XYZ within
the merge stage's accepted range, counted on a 0.1 m horizontal grid of the XYZ
frame. Where the source relates that frame to the site's fixed frame (``to_site``),
the same points are also binned on a ``COVERAGE_CELL_M`` grid of the site frame's
horizontal plane: scenes of one site that overlap share cells, which is what the
size-frequency analysis needs to count overlapping ground once
(``rockcat.catalog.unique``). A cell's key is floor(x / cell) * 2^32 + floor(y / cell)
+ 2^31 (int64, ordered by x then y), and a scene stores its cells as runs of
consecutive keys (``scenes.coverage_starts``, ``scenes.coverage_lengths``): a frame's
ground is a few hundred runs where it is thousands of cells.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from rockcat.config import PipelineConfig

#: Cell of the site-frame coverage grid (m): fine enough for the overlap of frames
#: that cover hundreds of square metres each, coarse enough to store a few thousand
#: cells per scene.
COVERAGE_CELL_M = 0.25
AREA_CELL_M = 0.1
_OFFSET = np.int64(1 << 31)


def cell_keys(xy: np.ndarray, cell_m: float) -> np.ndarray:
    """Return the sorted unique int64 keys of the ``cell_m`` cells holding the points
    ``xy`` (n, 2; m): key = ix * 2^32 + iy + 2^31, ix = floor(x / cell_m), iy likewise
    (|ix|, |iy| < 2^31: any site frame)."""
    ij = np.floor(np.asarray(xy, np.float64) / cell_m).astype(np.int64)
    return np.unique(ij[:, 0] * np.int64(1 << 32) + ij[:, 1] + _OFFSET)


def cell_runs(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return sorted unique cell keys as runs of consecutive keys: (first key of each
    run int64, run length int32); ``run_cells`` undoes it."""
    keys = np.asarray(keys, np.int64)
    first = np.flatnonzero(np.diff(keys, prepend=keys[:1] - 2) != 1)
    return keys[first], np.diff(np.append(first, keys.size)).astype(np.int32)


def run_cells(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Return the cell keys (int64) of runs (``cell_runs``), run by run."""
    starts = np.asarray(starts, np.int64)
    lengths = np.asarray(lengths, np.int64)
    base = np.repeat(starts - np.cumsum(lengths) + lengths, lengths)
    return base + np.arange(int(lengths.sum()), dtype=np.int64)


def union_cells(starts: np.ndarray, lengths: np.ndarray) -> int:
    """Return how many distinct cells the runs (``starts``, ``lengths``: the runs of
    several scenes together) cover: the length of the union of their key intervals."""
    starts = np.asarray(starts, np.int64)
    if starts.size == 0:
        return 0
    o = np.argsort(starts, kind="stable")
    s = starts[o]
    e = s + np.asarray(lengths, np.int64)[o]
    reach = np.maximum.accumulate(e)  # the furthest end of the runs so far
    before = np.concatenate([s[:1], reach[:-1]])
    return int(np.clip(e - np.maximum(s, before), 0, None).sum())


def _ground_points(state: xr.Dataset, config: PipelineConfig) -> np.ndarray | None:
    """Return the valid XYZ points (n, 3; m, the state's frame) within the accepted
    range of the camera centre, or ``None`` for a scene without an XYZ image."""
    if "xyz" not in state or state["xyz"].dims[0] != "y":
        return None
    max_range = 30.0
    for rs in config.pipelines.get("rover", ()):
        if hasattr(rs.params, "max_range_m"):
            max_range = rs.params.max_range_m
    pts = state["xyz"].values.reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)].astype(np.float64)
    if "camera" in state.attrs:
        c = np.asarray(json.loads(state.attrs["camera"])["c"])
        pts = pts[np.linalg.norm(pts - c, axis=1) <= max_range]
    return pts


def to_site_matrix(attrs) -> np.ndarray | None:
    """Return the state's ``to_site`` (4 x 4: its frame into the fixed frame named by
    ``site_frame``), or None when the source gave none."""
    return np.asarray(json.loads(attrs["to_site"]), float) if "to_site" in attrs else None


def ground_coverage(state: xr.Dataset, config: PipelineConfig) -> tuple[float | None, np.ndarray | None]:
    """Return the scene's imaged area (m^2) and its site-frame cells, from one pass over
    its ground points:

    * the area covered by valid XYZ within the accepted range: the occupied
      ``AREA_CELL_M`` cells of the XYZ frame's horizontal plane (a source may give it
      instead, attribute ``imaged_area_m2``; None for image-only scenes);
    * the sorted keys (``cell_keys``) of the ``COVERAGE_CELL_M`` cells of the site
      frame's horizontal (x, y) plane holding those points (None without XYZ or without
      a relation to a site frame)."""
    pts = _ground_points(state, config)
    if pts is None:
        return (float(state.attrs["imaged_area_m2"]) if "imaged_area_m2" in state.attrs else None), None
    area = float(len(cell_keys(pts[:, :2], AREA_CELL_M)) * AREA_CELL_M ** 2)
    m = to_site_matrix(state.attrs)
    if m is None:
        return area, None
    site = pts @ m[:3, :3].T + m[:3, 3]
    return area, cell_keys(site[:, :2], COVERAGE_CELL_M)
