"""Targeted plane fit and merge on a tilted plane with boxes on it (known answers)."""

import json

import numpy as np
import xarray as xr

from rockcat.plugins.rover import merge, planefit


def _scene(boxes, x0=4.0, noise=0.0, seed=0):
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


def test_box_on_tilted_plane_is_found_with_its_height():
    state = planefit.run(_scene([(80, 120, 80, 120, 0.15)]), PAPER)
    large = state["large_cand"].values
    assert large.max() == 1
    box = np.zeros_like(large, bool)
    box[80:120, 80:120] = True
    iou = ((large > 0) & box).sum() / ((large > 0) | box).sum()
    assert iou > 0.95
    h = state["ground_height_m"].values
    expected = 0.15 / np.sqrt(1 + 0.1**2 + 0.05**2)  # perpendicular height, eq. 4
    assert abs(np.median(h[85:115, 85:115]) - expected) < 0.002
    assert abs(np.median(h[62:75, 62:75])) < 0.002  # ground inside the rectangle lies on its plane
    assert np.isnan(h[10:30, 10:30]).all()  # no plane was fitted out there


def test_refits_under_the_plane_ignore_the_rock():
    # a block in one corner tilts a plain least-squares plane; refits under it do not
    from rockcat.plugins.rover.ground import fit_ground

    xyz = _scene([(150, 200, 150, 200, 0.3)])["xyz"].values.reshape(-1, 3).astype(float)
    a, b, c = fit_ground(xyz, refits=3)
    assert abs(a - -0.1) < 1e-6 and abs(b - -0.05) < 1e-6
    a0, b0, _ = fit_ground(xyz, refits=0)
    assert abs(a0 - -0.1) > 0.01 or abs(b0 - -0.05) > 0.01


def test_scene_ground_model_finds_a_rock_that_is_no_object():
    state = _scene([(80, 120, 80, 120, 0.15)])
    state["pf_objects"] = (("y", "x"), np.zeros((200, 200), np.int32))  # mean shift missed it
    assert planefit.run(state, PAPER)["large_cand"].values.max() == 0
    found = planefit.run(state, planefit.PlaneFitParams())["large_cand"].values
    box = np.zeros((200, 200), bool)
    box[80:120, 80:120] = True
    assert ((found > 0) & box).sum() / ((found > 0) | box).sum() > 0.9


def test_merge_keeps_real_rock_drops_low_relief_and_far():
    p = PAPER
    near = merge.run(planefit.run(_scene([(80, 120, 80, 120, 0.15)]), p), merge.MergeParams())
    assert near.sizes["rock"] == 1
    assert abs(near["relief_m"].values[0] - 0.15 / np.sqrt(1.0125)) < 0.01
    assert near["method"].values[0] == "large"
    assert 4.5 < near["range_m"].values[0] < 6.5
    # 3 cm box: found as rock pixels (> 2 cm) but dropped by the 5 cm relief test
    low = merge.run(planefit.run(_scene([(80, 120, 80, 120, 0.03)]), p), merge.MergeParams())
    assert low.sizes["rock"] == 0
    # same rock 35 m away: beyond the 30 m limit
    far = merge.run(planefit.run(_scene([(80, 120, 80, 120, 0.15)], x0=34.0), p), merge.MergeParams())
    assert far.sizes["rock"] == 0


def test_noise_raises_the_threshold():
    st = planefit.run(_scene([(80, 120, 80, 120, 0.15)], noise=0.01, seed=2), PAPER)
    large = st["large_cand"].values
    # no noise blobs around the box survive as separate rocks
    assert large.max() == 1
    assert (large > 0)[:60].sum() == 0
