"""Rocks of a picture from its per-pixel rock probability (``rock_pixels.py``).

1. Pixels that can never be rock are removed first: sky (classify's sky regions), pixels
   without data, and the black borders of stitched panoramas and PDS frames (dark,
   textureless areas connected to the picture's edge: :func:`black_border`).
2. Rock pixels are those whose probability exceeds the threshold.
3. Touching rocks are split where the rock area narrows: a watershed of the distance to
   the nearest non-rock pixel, seeded by its maxima that stand at least ``SPLIT_H`` of
   the local rock radius above the saddles between them (a waist of a blob separates
   two rocks, a bump on one outline does not).
4. Rocks lying mostly within ``BORDER_REACH`` working pixels of a black border are
   dropped (the border's step edge looks like a lit face beside a shadow to the
   features); so are rocks smaller than the minimum area, and slivers (minor / major axis of the footprint's
   second moments under ``MIN_AXIS_RATIO``), are dropped.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from skimage.segmentation import watershed

from rockcat.plugins.rover.extrema import h_maxima
from rockcat.plugins.rover.regions import relabel_sequential

BORDER_MAX_GREY = 0.02  # black border: darker than this share of the picture's 99th percentile
BORDER_MAX_STD = 0.01   # ... and flatter than this (same units)
SPLIT_H = 0.35          # watershed seeds: maxima this share of their radius above the saddles
BORDER_REACH = 6        # a black border's edge reads as a rock's shadow side for this many working px
MIN_AXIS_RATIO = 0.2    # a rock's footprint: minor / major axis at least this (slivers along horizons and
                        # frame edges are not rocks; a rock stands about half as high as it is wide)


def black_border(grey: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Return the picture's black border (bool): pixels near zero and without texture,
    connected to the picture's edge (stitched panoramas, PDS frames with missing rows)."""
    vals = grey[valid]
    if vals.size == 0:
        return ~valid
    top = float(np.percentile(vals, 99.0)) or 1.0
    g = np.where(valid, grey, 0.0).astype(np.float32) / np.float32(top)
    mean = ndi.uniform_filter(g, 5)
    std = np.sqrt(np.maximum(ndi.uniform_filter(g * g, 5) - mean * mean, 0.0))
    dark = (g < BORDER_MAX_GREY) & (std < BORDER_MAX_STD) | ~valid
    lab, n = ndi.label(dark)
    if n == 0:
        return dark
    edge = np.unique(np.r_[lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    edge = edge[edge > 0]
    border = np.isin(lab, edge)
    # the window's reach: the border's last dark pixels beside the picture are border too
    return border | (ndi.binary_dilation(border, iterations=2) & ((g < BORDER_MAX_GREY) | ~valid))


def near(mask: np.ndarray, reach_px: float) -> np.ndarray:
    """Return the pixels within ``reach_px`` of ``mask`` (bool; ``mask`` itself included)."""
    if not mask.any():
        return mask
    return ndi.distance_transform_edt(~mask) <= reach_px


def rocks_from_probability(prob: np.ndarray, excluded: np.ndarray, threshold: float, min_area_px: int,
                           doubtful: np.ndarray | None = None) -> np.ndarray:
    """Return rock labels (int32, 1..k in raster order, 0 none) from ``prob`` (P(rock) per
    pixel) outside ``excluded``: thresholded, split at waists; rocks under ``min_area_px``,
    slivers and rocks more than half on ``doubtful`` pixels dropped."""
    rock = (prob > threshold) & ~excluded
    rock = ndi.binary_opening(rock, structure=np.ones((3, 3), bool)) if rock.any() else rock
    if not rock.any():
        return np.zeros(prob.shape, np.int32)
    dist = ndi.distance_transform_edt(rock).astype(np.float32)
    # seeds: maxima of the distance standing out by SPLIT_H of the local radius (at least 1 px)
    h = np.maximum(SPLIT_H * ndi.maximum_filter(dist, size=9), 1.0)
    seeds = h_maxima(np.round(dist / h * 16).astype(np.int32), 16)  # in 1/16 of the local h
    markers, _ = ndi.label(seeds & rock, structure=np.ones((3, 3)))
    lab = watershed(-dist, markers, mask=rock)
    rest, _ = ndi.label(rock & (lab == 0))  # components without a seed are rocks of their own
    lab = np.where(rest > 0, rest + lab.max(), lab)
    area = np.bincount(lab.ravel())
    drop = (area < max(min_area_px, 1)) | (axis_ratio(lab) < MIN_AXIS_RATIO)
    if doubtful is not None:
        drop |= np.bincount(lab.ravel(), weights=doubtful.ravel(), minlength=area.size) > 0.5 * area
    drop[0] = True
    return relabel_sequential(np.where(drop[lab], 0, lab).astype(np.int32))


def axis_ratio(lab: np.ndarray) -> np.ndarray:
    """Return per label 0..max the minor / major axis ratio of its pixels' second moments
    (1 for a disc or a single pixel; label 0 included)."""
    rr, cc = np.nonzero(lab)
    k = lab[rr, cc]
    m = int(lab.max()) + 1
    n = np.maximum(np.bincount(k, minlength=m), 1)
    mr, mc = np.bincount(k, rr, m) / n, np.bincount(k, cc, m) / n
    vrr = np.bincount(k, rr * rr, m) / n - mr * mr + 1 / 12  # + a pixel's own extent
    vcc = np.bincount(k, cc * cc, m) / n - mc * mc + 1 / 12
    vrc = np.bincount(k, rr * cc, m) / n - mr * mc
    half, disc = 0.5 * (vrr + vcc), np.sqrt(0.25 * (vrr - vcc) ** 2 + vrc * vrc)
    return np.sqrt(np.maximum(half - disc, 0) / np.maximum(half + disc, 1e-12))
