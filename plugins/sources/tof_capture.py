"""``tof-capture`` source: a whole TOF capture directory as one scene.

A static sensor's capture holds several frames of the same view (repeated
exposures). This source merges them (enable it in place of ``tof``:
``[sources] enabled = ["mer", "tof-capture"]``):

* organized frames of one size are merged **per pixel**: the median of each pixel's
  valid returns (x, y, z and intensity; NaN and (0, 0, 0) are none), kept where at least half of the frames
  returned — TOF range noise falls as the square root of the frame count and mixed
  pixels at depth edges, which flicker between frames, drop out; the result is still
  an organized frame, so ``point_indices`` index it as they index one frame;
* frames that are not organized, or differ in size, are concatenated; ``raw_index``
  then runs over the frames in file-name order.

Scene id: ``tof:<capture directory>``; inputs: every frame and ``capture.json``.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Iterable

import numpy as np
import xarray as xr

from rockcat.errors import input_errors_only
from rockcat.plugin import ScanProblem, Source, scan_guarded
from rockcat.plugins.sources.tof import _read_points, _scene, _state
from rockcat.scene import Scene


def scan(root: Path, files: list[Path]) -> Iterable[Scene | ScanProblem]:
    """Yield one scene per directory holding PCD/PLY frames (headers only)."""
    by_dir: dict[Path, list[Path]] = defaultdict(list)
    for f in files:
        if f.suffix.lower() in (".pcd", ".ply"):
            by_dir[f.parent].append(f)
    for folder in sorted(by_dir):
        frames = sorted(by_dir[folder])
        yield scan_guarded(frames[0], "tof-capture", "tof", "frame",
                           lambda frames=frames: _scene(root, frames[0], frames, "tof-capture"))


def merge_frames(frames: list[tuple[np.ndarray, np.ndarray, int, int]]) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Merge frames (xyz (n, 3), intensity (n,) or None, width, height); see the module
    docstring. Returns the merged (xyz, intensity — None when a frame has none —, width,
    height)."""
    if any(f[1] is None for f in frames):  # a frame without intensity: the capture has none
        merged = merge_frames([(f[0], np.zeros(len(f[0]), np.float32), f[2], f[3]) for f in frames])
        return merged[0], None, merged[2], merged[3]
    sizes = {(w, h) for _, _, w, h in frames}
    if len(frames) > 1 and len(sizes) == 1 and next(iter(sizes))[1] > 1:
        xyz = np.stack([f[0] for f in frames])  # (frames, n, 3)
        inten = np.stack([f[1] for f in frames])
        ok = np.isfinite(xyz).all(axis=2) & np.isfinite(inten) & ~(xyz == 0).all(axis=2)  # (0, 0, 0): no return
        xyz = np.where(ok[..., None], xyz, np.nan)
        inten = np.where(ok, inten, np.nan)
        enough = ok.sum(axis=0) * 2 >= len(frames)
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN pixels stay NaN
                mx = np.nanmedian(xyz, axis=0)
                mi = np.nanmedian(inten, axis=0)
        mx[~enough] = np.nan
        mi[~enough] = np.nan
        w, h = next(iter(sizes))
        return mx.astype(np.float32), mi.astype(np.float32), w, h
    xyz = np.concatenate([f[0] for f in frames])
    inten = np.concatenate([f[1] for f in frames])
    return xyz, inten, int(xyz.shape[0]), 1


@input_errors_only("capture")
def load(scene: Scene) -> xr.Dataset:
    """Load and merge every frame of the capture. Raises only InputError (or OSError)."""
    n = int(scene.meta.get("frames", 1))
    frames = [_read_points(scene.path(i), scene.meta.get("intensity_field")) for i in range(n)]
    xyz, inten, w, h = merge_frames(frames)
    state = _state(scene, scene.path(0), xyz, inten, w, h)
    return state.assign_attrs(frames_merged=n)


SOURCE = Source(name="tof-capture", version="1.6", scan=scan, load=load, enabled_by_default=False,
                doc="TOF capture directories, all frames of a capture merged into one scene (per-pixel median)")
