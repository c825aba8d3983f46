"""Merge keeps compact protrusions and drops low sheets: a rock stands a fair part of its width."""

from rockcat.plugins.rover import merge, planefit
from boxes_scene import PAPER
from boxes_scene import boxes_scene as _scene


def _n_rocks(box) -> int:
    state = merge.run(planefit.run(_scene([box]), PAPER), merge.MergeParams())
    return int(state["rocks"].values.max())


def test_a_block_is_a_rock():
    assert _n_rocks((80, 120, 80, 120, 0.15)) == 1  # 0.4 m wide, 0.15 m high


def test_a_wide_low_sheet_is_not():
    # 1.2 m wide and 6 cm high: over the paper's 5 cm relief cut, but a sheet of soil
    assert _n_rocks((40, 160, 40, 160, 0.06)) == 0


def test_the_test_can_be_turned_off():
    state = merge.run(planefit.run(_scene([(40, 160, 40, 160, 0.06)]), PAPER), merge.MergeParams(min_top_aspect=0))
    assert int(state["rocks"].values.max()) == 1
