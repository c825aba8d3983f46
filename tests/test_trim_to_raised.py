"""Merge cuts a candidate to the part the scene ground model calls raised."""

import numpy as np

from rockcat.plugins.rover import merge


def test_soil_tail_is_cut_and_the_rock_kept():
    labels = np.zeros((60, 60), np.int32)
    labels[20:40, 10:50] = 1  # a candidate: a rock (columns 10-29) and a soil tail
    h = np.zeros((60, 60), np.float32)
    h[20:40, 10:30] = 0.15
    noise = np.full((60, 60), 0.01, np.float32)
    out = merge.trim_to_raised(labels, h, noise, merge.MergeParams())
    kept = out == 1
    assert kept[20:40, 10:30].all()  # the rock
    assert not kept[20:40, 32:50].any()  # the tail beyond the one-pixel margin
    assert kept[20:40, 30].all()  # the margin: the rock's edge pixels are kept


def test_a_mostly_flat_candidate_is_left_whole():
    labels = np.zeros((60, 60), np.int32)
    labels[10:50, 10:50] = 1
    h = np.zeros((60, 60), np.float32)
    h[28:32, 28:32] = 0.1  # 1 % raised: not this rule's business (merge's tests decide)
    out = merge.trim_to_raised(labels, h, np.full((60, 60), 0.01, np.float32), merge.MergeParams())
    assert (out == labels).all()


def test_noise_sets_what_is_raised():
    labels = np.zeros((40, 40), np.int32)
    labels[10:30, 5:35] = 1
    h = np.zeros((40, 40), np.float32)
    h[10:30, 5:20] = 0.05  # 5 cm: raised where the noise is 1 cm, not where it is 4 cm
    quiet = merge.trim_to_raised(labels, h, np.full((40, 40), 0.01, np.float32), merge.MergeParams())
    noisy = merge.trim_to_raised(labels, h, np.full((40, 40), 0.04, np.float32), merge.MergeParams())
    assert (quiet == 1).sum() < (labels == 1).sum()
    assert (noisy == labels).all()
