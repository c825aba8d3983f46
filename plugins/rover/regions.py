"""Per-region statistics and adjacency over a label image (vectorised)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from rockcat.plugins.rover.meanshift import _edges, _unique_pairs


def region_stats(labels: np.ndarray, values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (count, mean, std) of ``values`` per label ``0..n-1``."""
    flat = labels.ravel()
    v = values.ravel().astype(np.float64)
    cnt = np.bincount(flat, minlength=n).astype(np.float64)
    s1 = np.bincount(flat, weights=v, minlength=n)
    s2 = np.bincount(flat, weights=v * v, minlength=n)
    mean = s1 / np.maximum(cnt, 1)
    std = np.sqrt(np.maximum(s2 / np.maximum(cnt, 1) - mean * mean, 0))
    return cnt, mean, std


def adjacency(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return unique adjacent label pairs (a < b), 4-neighbourhood, sorted by (a, b)."""
    lab = np.ascontiguousarray(labels, dtype=np.int32)
    if lab.size == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    a, b = _unique_pairs(*_edges(lab), int(lab.max()) + 1)
    order = np.lexsort((b, a))
    return a[order], b[order]


def local_std(img: np.ndarray, valid: np.ndarray, size: int = 5) -> np.ndarray:
    """Return the standard deviation of ``img`` in a ``size`` x ``size`` window over the
    ``valid`` pixels only (missing data is not texture)."""
    f = np.where(valid, img.astype(np.float64), 0.0)
    w = np.maximum(ndi.uniform_filter(valid.astype(np.float64), size), 1e-9)
    m = ndi.uniform_filter(f, size) / w
    m2 = ndi.uniform_filter(f * f, size) / w
    return np.sqrt(np.maximum(m2 - m * m, 0))


def image_gradient(img8: np.ndarray) -> np.ndarray:
    """Return the Gaussian gradient magnitude (sigma 1 px) of the 8-bit image, in grey
    levels per pixel: the edge measure of the image-only grouping and of merge's
    far-field edge test."""
    return ndi.gaussian_gradient_magnitude(img8.astype(np.float64), 1.0)


def relabel_sequential(mask_labels: np.ndarray) -> np.ndarray:
    """Return labels renumbered 1..k in raster order of first pixel (0 stays 0)."""
    flat = mask_labels.ravel()
    ids, first = np.unique(flat, return_index=True)
    keep = ids != 0
    ids, first = ids[keep], first[keep]
    order = ids[np.argsort(first)]
    lut = np.zeros(int(flat.max()) + 1 if flat.size else 1, np.int32)
    lut[order] = np.arange(1, order.size + 1, dtype=np.int32)
    return lut[mask_labels]
