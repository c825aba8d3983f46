"""A tilted plane with boxes on it, as a rover scene state after classify: known answers
for the plane fit and merge tests."""

import json

import numpy as np
import xarray as xr

from rockcat.plugins.rover import planefit


def boxes_scene(boxes, x0=4.0, noise=0.0, seed=0):
    """A 200 x 200 XYZ grid over X in [x0, x0+2] m, Y in [-1, 1] m on the tilted ground
    Z = -(0.1 X + 0.05 Y) (Z down), with boxes (r0, r1, c0, c1, height_m) on it."""
    n = 200
    rows, cols = np.mgrid[0:n, 0:n]
    x = x0 + 2.0 * rows / n
    y = -1.0 + 2.0 * cols / n
    z = -(0.1 * x + 0.05 * y)
    seg = np.zeros((n, n), np.int32)
    for k, (r0, r1, c0, c1, h) in enumerate(boxes, start=1):
        z[r0:r1, c0:c1] -= h  # up is -Z
        seg[r0:r1, c0:c1] = k
    z = z + np.random.default_rng(seed).normal(0, noise, z.shape)
    xyz = np.stack([x, y, z], -1).astype(np.float32)
    state = xr.Dataset(
        {
            "xyz": (("y", "x", "xyz"), xyz, {"frame": "ROVER_FRAME"}),
            "segments": (("y", "x"), seg),
            "pf_objects": (("y", "x"), seg),
            "small_cand": (("y", "x"), np.zeros_like(seg)),
            "shadow": (("y", "x"), np.zeros((n, n), bool)),
            "sky": (("y", "x"), np.zeros((n, n), bool)),
            "contrast_ok": (("y", "x"), np.zeros((n, n), bool)),
            "image_dn": (("y", "x"), np.ones((n, n), np.float32)),
        },
        attrs={"camera": json.dumps({"c": [0.0, 0.0, -1.5], "a": [1, 0, 0], "h": [0, 1, 0], "v": [0, 0, 1]})},
    )
    return state


PAPER = planefit.PlaneFitParams(ground_window_m=0)  # object-driven fits only, as in the paper
