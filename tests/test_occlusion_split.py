"""Merge splits a candidate where the range jumps: one rock in front of another."""

import numpy as np

from rockcat.plugins.rover import merge


def _candidate(rng):
    labels = np.zeros(rng.shape, np.int32)
    labels[10:50, 10:50] = 1
    return labels


def test_a_range_jump_splits_two_rocks():
    rng = np.full((60, 60), 5.0)
    rng[:, 30:] = 5.4  # the right rock stands 0.4 m behind the left one
    rng += np.random.default_rng(0).normal(0, 0.002, rng.shape)
    out, cut_from = merge.split_at_occlusions(_candidate(rng), rng, merge.MergeParams())
    left, right = out[30, 20], out[30, 40]
    assert left > 0 and right > 0 and left != right
    assert (out[10:50, 10:30] == left).all() and (out[10:50, 30:50] == right).all()
    assert cut_from == {max(left, right): 1}


def test_a_smooth_surface_stays_whole():
    rows = np.arange(60, dtype=float)[:, None] * np.ones((1, 60))
    rng = 5.0 + 0.004 * rows  # a face sloping away: small steps between neighbours
    out, cut_from = merge.split_at_occlusions(_candidate(rng), rng, merge.MergeParams())
    assert out.max() == 1 and not cut_from


def test_a_small_rock_in_front_of_a_boulder_is_cut_out():
    rng = np.full((60, 60), 5.4)
    rng[40:50, 10:16] = 5.0  # 60 px of a small rock, 4 % of the candidate, 0.4 m nearer
    out, cut_from = merge.split_at_occlusions(_candidate(rng), rng, merge.MergeParams())
    assert out[45, 12] != out[20, 40] and len(cut_from) == 1
    assert (out[40:50, 10:16] == out[45, 12]).all()


def test_noisy_range_does_not_shatter_a_rock():
    rng = 12.0 + np.random.default_rng(1).normal(0, 0.15, (60, 60))  # stereo noise at 12 m
    out, cut_from = merge.split_at_occlusions(_candidate(rng), rng, merge.MergeParams())
    assert out.max() == 1 and not cut_from
    # without the noise floor the same candidate falls apart
    out, cut_from = merge.split_at_occlusions(_candidate(rng), rng, merge.MergeParams(occlusion_noise_k=0))
    assert cut_from


def test_far_candidates_are_not_split():
    rng = np.full((60, 60), 24.0)
    rng[:, 30:] = 25.0  # beyond occlusion_max_m the ground's own steps are this large
    out, _ = merge.split_at_occlusions(_candidate(rng), rng, merge.MergeParams())
    assert out.max() == 1
