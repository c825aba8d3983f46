"""``rover/segment``: 8-bit scaling and mean-shift segmentation (Di et al. sec. 2.1)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import xarray as xr

from rockcat.plugin import Stage
from rockcat.plugins.rover.pixels import scaled
from rockcat.plugins.rover.meanshift import segment


@dataclass(frozen=True)
class SegmentParams:
    """Mean-shift parameters; defaults are EDISON's, as used by Di et al."""

    spatial_radius: float = field(default=7.0, metadata={"help": "spatial bandwidth hs (full-resolution px)", "pixel_power": 1})
    range_radius: float = field(default=6.5, metadata={"help": "range bandwidth hr (8-bit grey levels)"})
    min_region: int = field(default=50, metadata={"help": "smallest region kept (px)"})
    scaling: Literal["percentile", "linear"] = field(
        default="percentile",
        metadata={"help": "12-bit to 8-bit: percentile stretch of valid pixels, or linear DN >> (bits-8)"},
    )
    percentile_low: float = field(default=0.5, metadata={"help": "stretch low end (percent of valid pixels)"})
    percentile_high: float = field(default=99.5, metadata={"help": "stretch high end (percent of valid pixels)"})
    bits: int = field(default=12, metadata={"help": "significant bits of the raw DN (linear scaling)"})
    speedup: bool = field(default=True, metadata={"help": "EDISON's high speed-up (basin of attraction)"})
    bright_quirk: bool = field(default=True, metadata={"help": "EDISON: range distances doubled above 80"})
    fusion_passes: int = field(default=2, metadata={"help": "fusing transitive-closure passes (EDISON: 2)"})


def to_8bit(dn: np.ndarray, params: SegmentParams) -> np.ndarray:
    """Return the 8-bit image (uint8) the paper's thresholds apply to; NaN -> 0."""
    valid = np.isfinite(dn)
    if params.scaling == "linear":
        out = np.where(valid, dn, 0) / float(1 << max(params.bits - 8, 0))
    else:
        vals = dn[valid]
        if vals.size == 0:
            return np.zeros(dn.shape, np.uint8)
        lo, hi = np.percentile(vals, [params.percentile_low, params.percentile_high])
        out = (np.where(valid, dn, lo) - lo) / max(hi - lo, 1e-9) * 255.0
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def run(state: xr.Dataset, params: SegmentParams) -> xr.Dataset:
    """Add ``image8`` (uint8) and ``segments`` (int32 labels 0..n-1) to the state."""
    params = scaled(params, state)
    img8 = to_8bit(state["image_dn"].values, params)
    labels = segment(img8, params.spatial_radius, params.range_radius, params.min_region,
                     params.speedup, params.bright_quirk, params.fusion_passes)
    return state.assign(
        image8=(("y", "x"), img8, {"units": "8-bit grey", "scaling": params.scaling}),
        segments=(("y", "x"), labels, {"description": "mean-shift regions"}),
    )


STAGE = Stage(
    name="meanshift",
    slot="rover/segment",
    version="1.2",
    params=SegmentParams,
    run=run,
    doc="EDISON-style joint spatial-range mean shift (flat kernel), region fusion and pruning",
    requires=("image_dn",),
    uses=("attrs.pixel_scale",),
    provides=("image8", "segments")
)
