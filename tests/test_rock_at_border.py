"""``at_image_border``: a rock whose footprint touches the image border is flagged,
its sizes being those of its visible part; a rock inside is not."""

import numpy as np
import xarray as xr

from rockcat.plugins.rover.shape import ShapeParams, run


def test_rocks_touching_the_border_are_flagged():
    rocks = np.zeros((80, 100), np.int32)
    rocks[0:10, 40:60] = 1  # cut by the top border
    rocks[30:50, 30:50] = 2  # inside
    rocks[60:80, 5:20] = 3  # cut by the bottom border
    rocks[35:45, 90:100] = 4  # cut by the right border
    rocks[1:12, 1:12] = 5  # one pixel in from the corner: inside
    state = xr.Dataset({"rocks": (("y", "x"), rocks)})
    out = run(state, ShapeParams())
    assert out["at_image_border"].values.tolist() == [True, False, True, True, False]
