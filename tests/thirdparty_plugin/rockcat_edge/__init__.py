"""A third-party stage plugin, written the way a contributor would.

``edge-shape`` fills the ``rover/shape`` slot: it runs the built-in shape analysis and
adds ``edge_contrast`` per rock — the mean 8-bit gradient magnitude on the rock's
boundary pixels. Values that are not catalogue columns reach the catalogue in the
``extra`` JSON column.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi

from rockcat.plugin import Stage
from rockcat.plugins.rover.shape import ShapeParams
from rockcat.plugins.rover.shape import run as builtin_shape


@dataclass(frozen=True)
class EdgeShapeParams(ShapeParams):
    """The built-in shape parameters plus the boundary width."""

    edge_px: int = field(default=1, metadata={"help": "boundary width for the edge contrast (px)"})


def run(state: xr.Dataset, params: EdgeShapeParams) -> xr.Dataset:
    """Run the built-in shape stage, then add ``edge_contrast`` (8-bit grey levels per px)."""
    state = builtin_shape(state, params)
    img = state["image8"].values.astype(float)
    grad = np.hypot(ndi.sobel(img, 0), ndi.sobel(img, 1)) / 8.0
    rocks = state["rocks"].values
    edge = rocks != ndi.grey_erosion(rocks, size=2 * params.edge_px + 1)
    n = int(rocks.max())
    sums = np.bincount(rocks[edge].ravel(), weights=grad[edge].ravel(), minlength=n + 1)
    cnt = np.bincount(rocks[edge].ravel(), minlength=n + 1)
    contrast = (sums / np.maximum(cnt, 1))[1:]
    return state.assign(edge_contrast=(("rock",), contrast))


STAGE = Stage(name="edge-shape", slot="rover/shape", version="0.1.0", params=EdgeShapeParams, run=run,
              doc="built-in shape analysis plus boundary edge contrast (third-party example)")
