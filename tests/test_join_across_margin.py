"""A rock that crosses the edge of the XYZ coverage is reported once: the margin part
its image candidate kept is joined into the range-based footprint that took the
rest (merge's ``join_across_margin``)."""

import numpy as np

from rockcat.plugins.rover.merge import join_across_margin

H, W = 60, 80
HAS_XYZ = np.zeros((H, W), bool)
HAS_XYZ[:, 10:] = True  # the left eye's first 10 columns: no range


def test_the_margin_part_of_a_rock_joins_its_range_part():
    source = np.zeros((H, W), np.int32)
    source[10:30, 0:26] = 1  # the image outlines one rock across the coverage edge
    rocks = np.zeros((H, W), np.int32)
    rocks[10:30, 0:10] = 1  # margin rock: what range left of the candidate
    rocks[10:31, 10:27] = 2  # range footprint of the rest (a pixel wider)
    into = join_across_margin(rocks, HAS_XYZ, np.array([True, False]), source)
    assert into.tolist() == [0, 2, 2]


def test_a_whole_rock_in_the_margin_keeps_off_a_soil_footprint_beside_it():
    source = np.zeros((H, W), np.int32)
    source[10:30, 0:12] = 1  # the rock, mostly in the margin
    rocks = np.zeros((H, W), np.int32)
    rocks[10:30, 0:10] = 1
    rocks[5:55, 10:60] = 2  # soil lifted by stereo noise, meeting it along the edge
    into = join_across_margin(rocks, HAS_XYZ, np.array([True, False]), source)
    assert into.tolist() == [0, 1, 2]


def test_rocks_meeting_away_from_the_edge_stay_apart():
    source = np.zeros((H, W), np.int32)
    source[10:30, 0:30] = 1
    rocks = np.zeros((H, W), np.int32)
    rocks[10:20, 0:10] = 1  # a margin rock on top of
    rocks[20:30, 0:30] = 2  # a rock reaching into the margin: they meet across rows
    into = join_across_margin(rocks, HAS_XYZ, np.array([True, False]), source)
    assert into.tolist() == [0, 1, 2]


def test_a_margin_rock_that_meets_no_rock_stays_itself():
    rocks = np.zeros((H, W), np.int32)
    rocks[10:30, 0:10] = 1
    rocks[40:50, 30:40] = 2
    source = (rocks > 0).astype(np.int32)
    into = join_across_margin(rocks, HAS_XYZ, np.array([True, False]), source)
    assert into.tolist() == [0, 1, 2]
