"""tof/segment: the watershed's points that the candidate's later steps cut off stay free
to seed a candidate of their own (all but a rim within a link of what is kept)."""

import numpy as np

from rockcat.plugins.tof.segment import _beyond


def test_points_cut_off_the_candidate_are_released_but_its_rim_is_not():
    g = np.arange(0.0, 1.2, 0.03)
    x, y = np.meshgrid(g, g[:10])
    pts = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 4.0)])  # a strip 1.2 m long
    region = np.arange(len(pts))  # the watershed ran over all of it
    kept = np.flatnonzero(pts[:, 0] < 0.5)  # what Algorithms 2 and 3 left: the first half
    convex = np.ones(len(pts), bool)  # no crease point (tof/segment's boundary_points)
    free = _beyond(pts, region, kept, convex, 0.075)
    edge = pts[kept, 0].max()  # the kept half ends at x = 0.48 m
    assert set(free) == set(np.flatnonzero(pts[:, 0] > edge + 0.075))
    convex[pts[:, 0] > 1.0] = False  # crease points are never released
    assert not (pts[_beyond(pts, region, kept, convex, 0.075), 0] > 1.0).any()
