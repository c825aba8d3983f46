"""Touching rocks are split at a significant saddle; one rock is not split by noise."""

import numpy as np

from rockcat.plugins.rover.planefit import split_touching


def _bumps(centres, shape=(80, 120), radius=14, height=0.12):
    r, c = np.mgrid[0 : shape[0], 0 : shape[1]]
    h = np.zeros(shape)
    for cr, cc in centres:
        h = np.maximum(h, height * np.sqrt(np.clip(1 - ((r - cr) ** 2 + (c - cc) ** 2) / radius**2, 0, None)))
    return h


def test_two_touching_rocks_become_two():
    h = _bumps([(40, 45), (40, 70)])
    parts = split_touching(h > 0.01, h, 0.02, 20)
    assert len(parts) == 2
    assert parts[0][40, 45] != parts[1][40, 45] and (parts[0][40, 45] or parts[1][40, 45])


def test_one_noisy_rock_stays_whole():
    rng = np.random.default_rng(0)
    h = _bumps([(40, 60)]) + rng.normal(0, 0.003, (80, 120))
    parts = split_touching(h > 0.02, h, 0.02, 20)
    assert len(parts) == 1


def test_a_rock_with_two_tops_stays_whole():
    # one 0.30 m-high rock whose top holds two bumps 4 cm apart in height from the
    # pass between them: deeper than the 2 cm noise threshold, but a small dip for
    # its height (touching rocks meet near the ground)
    r, c = np.mgrid[0:80, 0:120]
    body = 0.26 * np.sqrt(np.clip(1 - ((r - 40) ** 2 + (c - 60) ** 2) / 30.0**2, 0, None))
    bumps = _bumps([(40, 48), (40, 72)], radius=9, height=0.06)
    h = body + bumps
    parts = split_touching(h > 0.01, h, 0.02, 20)
    assert len(parts) == 1


def test_low_touching_rocks_split_at_the_stage_defaults():
    # two 9 cm rocks whose pass lies 3 cm under their tops, against a 4.5 cm detection
    # threshold (3 x 1.5 cm noise, as at ~8 m): with peaks required to rise the whole
    # threshold above the pass they stay one rock, at the default half of it they split
    from dataclasses import replace

    from rockcat.plugins.rover.planefit import PlaneFitParams, _hysteresis

    h = _bumps([(40, 51), (40, 69)], radius=12, height=0.09)
    assert abs(h[40, 60] - 0.0595) < 0.001  # the pass: 3 cm under the tops
    shape = h.shape
    full = (slice(0, shape[0]), slice(0, shape[1]))
    excluded = np.zeros(shape, bool)

    def count(p):
        return len(list(_hysteresis(h, 0.045, 0.0225, excluded, full, shape, p)))

    assert count(PlaneFitParams()) == 2
    assert count(replace(PlaneFitParams(), split_prominence=1.0)) == 1
