"""The scene's metric ground model (rockcat.plugins.rover.terrain), known answers."""

import dataclasses

import numpy as np

from rockcat.plugins.rover.planefit import PlaneFitParams
from rockcat.plugins.rover.terrain import GroundParams, _half_sample_mode, _noise_by_range, ground_model

#: the ground model as the plane-fit stage runs it by default
PAPER = GroundParams(refits=PlaneFitParams().refits, min_cells=PlaneFitParams().min_points)


def test_half_sample_mode_finds_the_ground_under_a_majority_of_rocks():
    rng = np.random.default_rng(0)
    ground = rng.normal(0.0, 0.005, 4000)
    rocks = rng.uniform(0.03, 0.3, 6000)  # 60 % of the values are rock tops
    x = np.concatenate([ground, rocks])
    assert abs(_half_sample_mode(x)) < 0.003
    assert np.median(x) > 0.03  # a median would sit on the rocks


def test_noise_counts_the_model_standing_above_a_bins_ground():
    # heights are thresholded against the model's datum (0): where a range bin's ground
    # lies 1 cm under it, that misfit is error too and the noise reads about 1.5 cm;
    # where the ground lies above the datum, the noise is the spread below that ground
    rng = np.random.default_rng(2)
    ranges = np.full(5000, 3.5)
    under = _noise_by_range(rng.normal(-0.01, 0.004, 5000), ranges, 1.0, 200)
    over = _noise_by_range(rng.normal(0.01, 0.004, 5000), ranges, 1.0, 200)
    assert 0.012 < np.median(under) < 0.018
    assert 0.003 < np.median(over) < 0.005


def _tilted_ground(n: int = 600):
    """X, Y and Z (m, Z down) of a 6 m x 6 m ground tilted by 0.15 and 0.08, seen as an
    n x n grid."""
    rows, cols = np.mgrid[0:n, 0:n]
    x = 2.0 + 6.0 * rows / n
    y = -3.0 + 6.0 * cols / n
    return x, y, -(0.15 * x - 0.08 * y)


def _field(cover: float, noise: float, seed: int = 0):
    """The tilted ground as a 600 x 600 XYZ grid, with square rocks 0.1-0.3 m high
    covering about ``cover`` of it."""
    rng = np.random.default_rng(seed)
    n = 600
    x, y, z = _tilted_ground(n)
    rock = np.zeros((n, n), bool)
    lift = np.zeros((n, n))
    while rock.mean() < cover:
        r, c, s = rng.integers(0, n - 40), rng.integers(0, n - 40), rng.integers(15, 40)
        rock[r:r + s, c:c + s] = True
        lift[r:r + s, c:c + s] = rng.uniform(0.1, 0.3)
    z = z - lift + rng.normal(0, noise, z.shape)
    return np.stack([x, y, z], -1).astype(np.float32), rock, lift


def test_ground_and_noise_under_a_dense_rock_field():
    xyz, rock, lift = _field(cover=0.55, noise=0.004)
    gm = ground_model(xyz, np.ones(rock.shape, bool), np.array([0.0, 0.0, -1.5]), PAPER)
    norm = np.sqrt(1 + 0.15**2 + 0.08**2)
    ground = gm.height_m[~rock]
    assert abs(np.nanmedian(ground)) < 0.004  # the datum is the ground, not the rocks
    tops = gm.height_m[rock] - lift[rock] / norm
    assert abs(np.nanmedian(tops)) < 0.006  # rock heights above the right ground
    assert 0.003 < np.nanmedian(gm.noise_m) < 0.006  # the injected 4 mm, not the rocks' spread


def _boulder(side: float):
    """The tilted ground with one flat-topped boulder, ``side`` metres square and
    0.25 m high, at X = 5 m, Y = 0, and 3 mm noise; returns (xyz, boulder mask)."""
    x, y, z = _tilted_ground()
    box = (np.abs(x - 5.0) < side / 2) & (np.abs(y) < side / 2)
    z = z - 0.25 * box + np.random.default_rng(1).normal(0, 0.003, x.shape)
    return np.stack([x, y, z], -1).astype(np.float32), box


def test_the_coarse_scale_keeps_a_boulder_wider_than_the_fine_window():
    # a 0.9 m boulder fills the 0.85 m windows around it: one scale stands the ground
    # on it and halves its top; the 1.55 m scale takes over where the fine ground rises
    # more than 5 cm above it
    xyz, box = _boulder(0.9)
    one = ground_model(xyz, np.ones(box.shape, bool), np.array([0.0, 0.0, -1.5]), dataclasses.replace(PAPER, coarse_window_m=0.0))
    two = ground_model(xyz, np.ones(box.shape, bool), np.array([0.0, 0.0, -1.5]), PAPER)
    assert (one.height_m[box] > 0.2).mean() < 0.6
    assert (two.height_m[box] > 0.2).mean() > 0.99
    assert abs(np.nanmedian(two.height_m[box]) - 0.25 / np.sqrt(1 + 0.15**2 + 0.08**2)) < 0.01
    assert abs(np.nanmedian(two.height_m[~box])) < 0.002


def test_no_points_no_model():
    xyz = np.full((20, 20, 3), np.nan, np.float32)
    gm = ground_model(xyz, np.ones((20, 20), bool), np.zeros(3), PAPER)
    assert np.isnan(gm.height_m).all() and np.isnan(gm.noise_m).all()


def test_a_stray_point_far_away_does_not_size_the_model():
    # the cell grid spans the points' bounding box: one point 5 km out (a mismatch in
    # a real XYZ product) would make it 10^10 cells; points beyond max_range_m are left out
    xyz, rock, _ = _field(cover=0.2, noise=0.004)
    xyz[0, 0] = (5000.0, 3000.0, 0.0)
    gm = ground_model(xyz, np.ones(rock.shape, bool), np.array([0.0, 0.0, -1.5]), PAPER)
    assert np.isnan(gm.height_m[0, 0])
    assert abs(np.nanmedian(gm.height_m[~rock])) < 0.004
