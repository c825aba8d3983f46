"""Merge measures a rock's height difference down to its base, not to where its
candidate ends on the flank (the 0.02 m plane-fit threshold, or the trim to raised
pixels, leaves the footprint's edge above the ground)."""

import numpy as np

from rockcat.plugins.rover import merge, planefit
from boxes_scene import PAPER
from boxes_scene import boxes_scene as _scene


def _dome_scene(height: float = 0.06, radius_px: int = 30):
    """The tilted test ground with a paraboloid dome ``height`` m high and
    ``radius_px`` px (1 cm each) in radius at the centre, given as one object."""
    state = _scene([])
    rows, cols = np.mgrid[0:200, 0:200]
    r2 = ((rows - 100) ** 2 + (cols - 100) ** 2) / radius_px**2
    dome = np.where(r2 < 1, height * (1 - r2), 0.0)
    xyz = state["xyz"].values.copy()
    xyz[..., 2] -= dome.astype(np.float32)  # up is -Z
    seg = (r2 < 1).astype(np.int32)
    return state.assign(xyz=(("y", "x", "xyz"), xyz), segments=(("y", "x"), seg), pf_objects=(("y", "x"), seg))


def test_a_6_cm_dome_passes_the_5_cm_cut():
    state = planefit.run(_dome_scene(), PAPER)
    # the candidate as the trim to raised pixels leaves it: the part more than 0.02 m
    # up, its edge 2 cm up the flank (radius 24.5 of the dome's 30 px)
    rows, cols = np.mgrid[0:200, 0:200]
    core = 0.06 * (1 - ((rows - 100) ** 2 + (cols - 100) ** 2) / 30**2) > 0.02
    state["large_cand"] = (("y", "x"), core.astype(np.int32))
    p = merge.MergeParams(min_top_aspect=0)
    out = merge.run(state, p)
    assert out["rocks"].values.max() == 1
    assert 0.055 < float(out["relief_m"].values[0]) <= 0.061
    # a 2 px rim stays on the flank: the rock measured 4.5 cm and was dropped
    assert merge.run(state, merge.MergeParams(min_top_aspect=0, relief_rim=0))["rocks"].values.max() == 0
