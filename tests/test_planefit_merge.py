"""Targeted plane fit and merge on a tilted plane with boxes on it (known answers)."""

import numpy as np

from boxes_scene import PAPER
from boxes_scene import boxes_scene as _scene
from rockcat.plugins.rover import merge, planefit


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
