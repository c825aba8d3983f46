"""A third-party stage plugin, written the way a contributor would.

``edge-shape`` fills the ``rover/shape`` slot: it runs the built-in shape analysis
(``di-shape``, with its default parameters, found through the plugin registry) and
adds ``edge_contrast`` per rock — the mean 8-bit gradient magnitude on the rock's
boundary pixels. Values that are not catalogue columns reach the catalogue in the
``extra`` JSON column. It uses only rockcat's public plugin API (``rockcat.plugin``),
and declares its state contract so that a pipeline is checked before any scene runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi

from rockcat.plugin import Stage, stages

BASE = "di-shape"  # the built-in stage this one extends


@dataclass(frozen=True)
class EdgeShapeParams:
    """The boundary width of the edge contrast."""

    edge_px: int = field(default=1, metadata={"help": "boundary width for the edge contrast (px)"})


def run(state: xr.Dataset, params: EdgeShapeParams) -> xr.Dataset:
    """Run the built-in shape stage, then add ``edge_contrast`` (8-bit grey levels per px)."""
    base = stages()[BASE]  # looked up when the stage runs: the registry is loading this module at import
    state = base.run(state, base.params())
    img = state["image8"].values.astype(float)
    grad = np.hypot(ndi.sobel(img, 0), ndi.sobel(img, 1)) / 8.0
    rocks = state["rocks"].values
    edge = rocks != ndi.grey_erosion(rocks, size=2 * params.edge_px + 1)
    n = int(rocks.max())
    sums = np.bincount(rocks[edge].ravel(), weights=grad[edge].ravel(), minlength=n + 1)
    cnt = np.bincount(rocks[edge].ravel(), minlength=n + 1)
    contrast = (sums / np.maximum(cnt, 1))[1:]
    return state.assign(edge_contrast=(("rock",), contrast))


STAGE = Stage(name="edge-shape", slot="rover/shape", version="0.2.0", params=EdgeShapeParams, run=run,
              doc="built-in shape analysis plus boundary edge contrast (third-party example)",
              requires=("rocks", "image8"), uses=("xyz", "plane", "method", "attrs.camera", "attrs.to_level"),
              provides=("edge_contrast", "diameter_m", "width_m", "height_m", "ellipse_a_px"))
