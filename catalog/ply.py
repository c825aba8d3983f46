"""Labelled point clouds as binary PLY (opens in any point-cloud viewer)."""

from __future__ import annotations

import numpy as np
import xarray as xr


def labelled_ply(state: xr.Dataset) -> bytes:
    """Return a binary little-endian PLY of the loaded points: ``x y z`` (m, sensor
    frame), ``intensity``, ``label`` (boulder number, 0 = pile), ``raw_index`` (row-major
    index into the organized frame) and ``red green blue`` (a colour per boulder)."""
    xyz = state["xyz"].values.astype("<f4")
    lab = state["point_label"].values.astype("<i4")
    n = len(xyz)
    rng = np.random.default_rng(7)
    palette = np.vstack([[150, 150, 150], rng.integers(40, 256, (max(int(lab.max()), 0) + 1, 3))]).astype(np.uint8)
    colour = palette[np.clip(lab, 0, None) if lab.max() >= 0 else 0]
    colour[lab == 0] = (150, 150, 150)
    rec = np.empty(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("label", "<i4"),
                             ("raw_index", "<i4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    rec["intensity"] = state["intensity"].values
    rec["label"] = lab
    rec["raw_index"] = state["raw_index"].values
    rec["red"], rec["green"], rec["blue"] = colour[:, 0], colour[:, 1], colour[:, 2]
    header = ("ply\nformat binary_little_endian 1.0\ncomment rockcat labelled TOF frame\n"
              f"element vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
              "property int label\nproperty int raw_index\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
              "end_header\n")
    return header.encode("ascii") + rec.tobytes()
