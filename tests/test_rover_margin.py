"""A rock half in the stereo margin (no XYZ) is completed there from the image
segments that are its own, and nothing else is (merge's ``complete_into_margin``)."""

import numpy as np

from rockcat.plugins.rover.merge import complete_into_margin

FAR = np.zeros(3, bool)  # per rock label 0..2: both rocks beyond the near range
NEAR = np.array([False, True, True])


def _scene():
    """A 40 x 60 image whose first 20 columns have no XYZ; a rock disc (radius 8 px)
    centred on column 22, one mean-shift segment (the image sees the whole rock,
    stereo only its part right of column 20); the soil is the background segment; a
    second rock, wholly with XYZ, at column 45."""
    rows, cols = np.mgrid[0:40, 0:60]
    disc = (rows - 20) ** 2 + (cols - 22) ** 2 <= 64
    has_xyz = cols >= 20
    segments = np.ones((40, 60), np.int32)  # soil: the background segment
    segments[disc] = 2
    other = (rows - 20) ** 2 + (cols - 45) ** 2 <= 25
    segments[other] = 4
    rocks = np.zeros((40, 60), np.int32)
    rocks[disc & has_xyz] = 1  # the range footprint stops at the margin
    rocks[other] = 2
    return rocks, segments, has_xyz, disc, other


def test_a_rock_cut_by_the_stereo_margin_is_completed_from_its_segments():
    rocks, segments, has_xyz, disc, other = _scene()
    out = complete_into_margin(rocks, segments, has_xyz, np.zeros_like(has_xyz), 0.7, FAR)
    assert np.array_equal(out == 1, disc)  # the whole disc
    assert np.array_equal(out == 2, other)  # the other rock untouched
    assert not (out[~disc & ~other] > 0).any()  # the soil segment, with XYZ mostly soil, adds nothing


def test_soil_sky_and_other_rocks_are_never_added():
    rocks, segments, has_xyz, disc, other = _scene()
    sky = np.zeros_like(has_xyz)
    sky[:5] = True  # sky along the top, also without XYZ
    segments[:5] = 2  # even in the rock's own segment
    out = complete_into_margin(rocks, segments, has_xyz, sky, 0.7, FAR)
    assert not (out[:5] > 0).any()
    # a segment shared about equally by rock and soil is not the rock's
    rocks, segments, has_xyz, disc, other = _scene()
    half = (segments == 2) | ((segments == 1) & (np.arange(60)[None, :] < 30) & (np.arange(40)[:, None] < 12))
    segments[half] = 2
    out = complete_into_margin(rocks, segments, has_xyz, np.zeros_like(has_xyz), 0.7, FAR)
    assert np.array_equal(out, rocks)
    # nothing to complete where every pixel has XYZ
    assert np.array_equal(complete_into_margin(rocks, segments, np.ones_like(has_xyz), np.zeros_like(has_xyz), 0.7, FAR), rocks)


def test_a_segment_mostly_beyond_the_correlators_reach_adds_nothing():
    rocks, segments, has_xyz, disc, other = _scene()
    # the rock's segment runs on over a wide far region without XYZ (40 x 20 px): its few
    # pixels with XYZ are all the rock's, but most of it was never measured
    has_xyz = has_xyz.copy()
    far = np.zeros_like(has_xyz)
    far[:, :20] = True
    segments[far] = 2
    out = complete_into_margin(rocks, segments, has_xyz, np.zeros_like(has_xyz), 0.7, FAR)
    assert (segments == 2).sum() > 5 * (has_xyz & (segments == 2)).sum()
    assert np.array_equal(out, rocks)
    # near the camera too: the segment would more than quadruple the rock
    assert np.array_equal(complete_into_margin(rocks, segments, has_xyz, np.zeros_like(has_xyz), 0.7, NEAR), rocks)


def test_a_near_rock_takes_its_segment_that_stereo_barely_saw():
    rows, cols = np.mgrid[0:40, 0:60]
    disc = (rows - 20) ** 2 + (cols - 24) ** 2 <= 100  # radius 10 px, centred on column 24
    has_xyz = cols >= 23
    segments = np.ones((40, 60), np.int32)
    segments[disc & (cols >= 24)] = 2  # the rock's right half: one segment, all with XYZ
    segments[disc & (cols < 24)] = 3  # its left half: mostly in the margin
    rocks = np.zeros((40, 60), np.int32)
    rocks[disc & has_xyz] = 1
    left = segments == 3
    assert (left & has_xyz).sum() < 0.2 * left.sum()  # too little XYZ for the far-field rule
    far = complete_into_margin(rocks, segments, has_xyz, np.zeros_like(has_xyz), 0.7, np.zeros(2, bool))
    assert np.array_equal(far, rocks)
    near = complete_into_margin(rocks, segments, has_xyz, np.zeros_like(has_xyz), 0.7, np.array([False, True]))
    assert np.array_equal(near == 1, disc)
