"""Pixel-unit parameters on binned products.

The rover stages' pixel parameters (the paper's 7 px spatial radius and 800 px small
objects, and ours) are full-resolution pixels. A product binned on board
(MER: ``PIXEL_AVERAGING_HEIGHT`` / ``_WIDTH`` of ``INSTRUMENT_STATE_PARMS``, e.g. 2 for a
512 x 512 Navcam frame) has pixels k times larger, so the same rock covers k^2 times
fewer of them: the source sets the state attribute ``pixel_scale`` = 1/k, and each
stage scales the parameters whose field metadata says ``pixel_power`` (1 for lengths,
2 for areas) — a third-party stage declares its own the same way. Sample sizes (the 50 px
minimum region over which a region's mean and spread are taken) are not scaled.
Full-resolution frames (k = 1) and pictures without that label keep the parameters
as given.
"""

from __future__ import annotations

import dataclasses

import xarray as xr


def pixel_scale(state: xr.Dataset) -> float:
    """Return the state's pixel scale (1 / on-board binning; 1.0 when unknown)."""
    return float(state.attrs.get("pixel_scale", 1.0))


def scaled(params, state: xr.Dataset):
    """Return ``params`` with every field whose metadata declares ``pixel_power`` (1: a
    length in px, 2: an area in px^2) scaled to the state's pixels; integer fields stay
    integers of at least 1."""
    s = pixel_scale(state)
    if s == 1.0:
        return params
    change = {}
    for f in dataclasses.fields(params):
        power = f.metadata.get("pixel_power")
        if power:
            v = getattr(params, f.name)
            new = v * s ** power
            change[f.name] = max(1, int(round(new))) if isinstance(v, int) else new
    return dataclasses.replace(params, **change)
