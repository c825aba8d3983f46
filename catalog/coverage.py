"""The ground a scene covers: its imaged area and its cells in the site frame.

The imaged area (``scenes.imaged_area_m2``) is the ground covered by valid XYZ within
the merge stage's accepted range, counted on a 0.1 m horizontal grid of the XYZ
frame; ``scenes.area_by_range_m2`` splits it into 1 m bands of distance from the
camera centre (a cell counts in the band of its nearest point), so that a
size-frequency analysis can keep to the near field, where the catalogue is complete.
Where the source relates the XYZ frame to the site's fixed frame (``to_site``), the
same points are also binned on a ``COVERAGE_CELL_M`` grid of the site frame's
horizontal plane: scenes of one site that overlap share cells, which is what the
size-frequency analysis needs to count overlapping ground once
(``rockcat.catalog.unique``). A cell's key is floor(x / cell) * 2^32 + floor(y / cell)
+ 2^31 (int64, ordered by x then y), and a scene stores its cells as runs of
consecutive keys of one range band (``scenes.coverage_starts``, ``coverage_lengths``,
``coverage_bands``): a frame's ground is a few hundred runs where it is thousands of
cells.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rockcat import state_attrs

if TYPE_CHECKING:  # the size-frequency analysis reads areas without the pipeline's imports
    import xarray as xr

#: Cell of the site-frame coverage grid (m): fine enough for the overlap of frames
#: that cover hundreds of square metres each, coarse enough to store a few thousand
#: cells per scene.
COVERAGE_CELL_M = 0.25
AREA_CELL_M = 0.1
#: Width of the range bands of ``area_by_range_m2`` and ``coverage_bands`` (m).
RANGE_BAND_M = 1.0
_OFFSET = np.int64(1 << 31)


def _point_keys(xy: np.ndarray, cell_m: float) -> np.ndarray:
    ij = np.floor(np.asarray(xy, np.float64) / cell_m).astype(np.int64)
    return ij[:, 0] * np.int64(1 << 32) + ij[:, 1] + _OFFSET


def cell_keys(xy: np.ndarray, cell_m: float) -> np.ndarray:
    """Return the sorted unique int64 keys of the ``cell_m`` cells holding the points
    ``xy`` (n, 2; m): key = ix * 2^32 + iy + 2^31, ix = floor(x / cell_m), iy likewise
    (|ix|, |iy| < 2^31: any site frame)."""
    return np.unique(_point_keys(xy, cell_m))


def banded_cells(xy: np.ndarray, band: np.ndarray, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the sorted unique keys (``cell_keys``) of the cells holding the points
    ``xy`` (n, 2; m) and each cell's range band: the smallest ``band`` (n,) among its
    points."""
    k = _point_keys(xy, cell_m)
    o = np.lexsort((band, k))
    k, b = k[o], np.asarray(band)[o]
    first = np.flatnonzero(np.diff(k, prepend=k[:1] - 1) != 0)
    return k[first], b[first]


def cell_runs(keys: np.ndarray, bands: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return sorted unique cell keys as runs of consecutive keys — of one band each,
    given the cells' ``bands`` — as (first key of each run int64, run length int32);
    ``run_cells`` undoes it. ``run_bands`` gives each run's band."""
    keys = np.asarray(keys, np.int64)
    cut = np.diff(keys, prepend=keys[:1] - 2) != 1
    if bands is not None:
        cut |= np.diff(np.asarray(bands), prepend=-1) != 0
    first = np.flatnonzero(cut)
    return keys[first], np.diff(np.append(first, keys.size)).astype(np.int32)


def run_bands(keys: np.ndarray, bands: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Return the band (int8) of each run of ``cell_runs(keys, bands)`` (``starts``)."""
    return np.asarray(bands, np.int8)[np.searchsorted(keys, starts)]


def run_cells(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Return the cell keys (int64) of runs (``cell_runs``), run by run."""
    starts = np.asarray(starts, np.int64)
    lengths = np.asarray(lengths, np.int64)
    base = np.repeat(starts - np.cumsum(lengths) + lengths, lengths)
    return base + np.arange(int(lengths.sum()), dtype=np.int64)


def scene_areas(imaged_area_m2: np.ndarray, area_by_range_m2: Sequence | None = None,
                bands: tuple[int, int] | None = None) -> np.ndarray:
    """Return each scene's imaged area (m^2): ``imaged_area_m2``, or with ``bands`` =
    (first, end) the sum of its ``area_by_range_m2`` (one list of band areas per
    scene) over those range bands."""
    if bands is None:
        return np.asarray(imaged_area_m2, float)
    return np.array([float(np.sum(v[bands[0]:bands[1]])) for v in area_by_range_m2], float)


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


def _ground_points(state: xr.Dataset) -> tuple[np.ndarray, np.ndarray, int] | None:
    """Return the valid XYZ points (n, 3; m, the state's frame) within the accepted
    range of the camera centre (the frame's origin without a camera model, as for the
    rocks' ``range_m``), their range bands (``RANGE_BAND_M`` wide, int8) and the number
    of bands; ``None`` for a scene without an XYZ image."""
    if "xyz" not in state or state["xyz"].dims[0] != "y":
        return None
    pts = state["xyz"].values.reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)].astype(np.float64)
    c = state_attrs.camera_centre(state)
    r = np.linalg.norm(pts - c, axis=1)
    # the range within which the merge stage accepted rocks (its ``accepted_range_m``
    # attribute); a merge plugin that states none accepted all of it
    max_range = float(state.attrs.get("accepted_range_m", r.max() if r.size else 0.0))
    n_bands = max(int(np.ceil(max_range / RANGE_BAND_M)), 1)
    near = r <= max_range
    band = np.minimum(r[near] // RANGE_BAND_M, n_bands - 1).astype(np.int8)
    return pts[near], band, n_bands


def to_site_matrix(attrs) -> np.ndarray | None:
    """Return the state's ``to_site`` (4 x 4: its frame into the fixed frame named by
    ``site_frame``), or None when the source gave none."""
    return state_attrs.to_site(attrs)


@dataclass(frozen=True)
class GroundCoverage:
    """The ground a scene covers (see the module docstring); every field None when
    unknown."""

    area_m2: float | None = None  # imaged area (m^2)
    area_by_range_m2: np.ndarray | None = None  # per range band: [i, i + 1) x RANGE_BAND_M from the camera (m^2)
    cells: np.ndarray | None = None  # sorted site-frame cell keys (int64)
    cell_bands: np.ndarray | None = None  # range band of each cell's nearest point (int8)


def ground_coverage(state: xr.Dataset) -> GroundCoverage:
    """Return the scene's ground coverage, from one pass over its ground points:

    * the area covered by valid XYZ within the accepted range: the occupied
      ``AREA_CELL_M`` cells of the XYZ frame's horizontal plane (a source may give it
      instead, attribute ``imaged_area_m2``; None for image-only scenes), and the same
      cells by range band (ranges from the camera centre, or the frame's origin);
    * the sorted keys (``cell_keys``) of the ``COVERAGE_CELL_M`` cells of the site
      frame's horizontal (x, y) plane holding those points (None without XYZ or without
      a relation to a site frame), with their range bands."""
    got = _ground_points(state)
    if got is None:
        return GroundCoverage(float(state.attrs["imaged_area_m2"]) if "imaged_area_m2" in state.attrs else None)
    pts, band, n_bands = got
    m = to_site_matrix(state.attrs)
    site = pts @ m[:3, :3].T + m[:3, 3] if m is not None else None
    _, area_bands = banded_cells(pts[:, :2], band, AREA_CELL_M)
    by_range = np.bincount(area_bands, minlength=n_bands) * AREA_CELL_M ** 2
    if site is None:
        return GroundCoverage(float(by_range.sum()), by_range)
    cells, cell_bands = banded_cells(site[:, :2], band, COVERAGE_CELL_M)
    return GroundCoverage(float(by_range.sum()), by_range, cells, cell_bands)
