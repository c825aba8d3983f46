"""Rocks of a picture from its per-pixel rock probability (``rock_pixels.py``).

1. Pixels that can never be rock are removed first: sky (classify's sky regions), pixels
   without data, and the black borders of stitched panoramas and PDS frames (dark,
   textureless areas connected to the picture's edge: :func:`black_border`).
2. Rock pixels are those whose probability exceeds the threshold.
3. Touching rocks are split where the rock area narrows: a watershed of the distance to
   the nearest non-rock pixel, seeded by its maxima that stand at least ``SPLIT_H`` of
   the local rock radius above the saddles between them (a waist of a blob separates
   two rocks, a bump on one outline does not).
4. Rocks smaller than the minimum area are dropped.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from skimage.morphology import h_maxima
from skimage.segmentation import watershed

from rockcat.plugins.rover.regions import relabel_sequential

BORDER_MAX_GREY = 0.02  # black border: darker than this share of the picture's 99th percentile
BORDER_MAX_STD = 0.01   # ... and flatter than this (same units)
SPLIT_H = 0.35          # watershed seeds: maxima this share of their radius above the saddles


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


def rocks_from_probability(prob: np.ndarray, excluded: np.ndarray, threshold: float, min_area_px: int) -> np.ndarray:
    """Return rock labels (int32, 1..k in raster order, 0 none) from ``prob`` (P(rock) per
    pixel) outside ``excluded``: thresholded, split at waists, rocks under ``min_area_px``
    dropped."""
    rock = (prob > threshold) & ~excluded
    rock = ndi.binary_opening(rock, structure=np.ones((3, 3), bool)) if rock.any() else rock
    if not rock.any():
        return np.zeros(prob.shape, np.int32)
    dist = ndi.distance_transform_edt(rock).astype(np.float32)
    # seeds: maxima of the distance standing out by SPLIT_H of the local radius (at least 1 px)
    h = np.maximum(SPLIT_H * ndi.maximum_filter(dist, size=9), 1.0)
    seeds = h_maxima(dist / h, 1.0)
    markers, _ = ndi.label(seeds & rock, structure=np.ones((3, 3)))
    lab = watershed(-dist, markers, mask=rock)
    rest, _ = ndi.label(rock & (lab == 0))  # components without a seed are rocks of their own
    lab = np.where(rest > 0, rest + lab.max(), lab)
    area = np.bincount(lab.ravel())
    small = area < max(min_area_px, 1)
    small[0] = True
    return relabel_sequential(np.where(small[lab], 0, lab).astype(np.int32))
