"""Per-region statistics and adjacency over a label image (vectorised)."""

from __future__ import annotations

import numba as nb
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


@nb.njit(cache=True)
def _ring_contrast(seg, ids, boxes, bg, img, ring_px, min_ring):
    out = np.full(ids.size, np.nan)
    big = 1 << 30
    for q in range(ids.size):
        r, (r0, r1, c0, c1) = ids[q], boxes[q]
        h, w = r1 - r0, c1 - c0
        d = np.full((h, w), big, np.int64)
        for i in range(h):
            for j in range(w):
                if seg[r0 + i, c0 + j] == r:
                    d[i, j] = 0
        # city-block distance in the window, two passes: the pixels k iterations of a
        # 4-connected dilation reach are those within distance k
        for i in range(h):
            for j in range(w):
                if i > 0 and d[i - 1, j] + 1 < d[i, j]:
                    d[i, j] = d[i - 1, j] + 1
                if j > 0 and d[i, j - 1] + 1 < d[i, j]:
                    d[i, j] = d[i, j - 1] + 1
        for i in range(h - 1, -1, -1):
            for j in range(w - 1, -1, -1):
                if i < h - 1 and d[i + 1, j] + 1 < d[i, j]:
                    d[i, j] = d[i + 1, j] + 1
                if j < w - 1 and d[i, j + 1] + 1 < d[i, j]:
                    d[i, j] = d[i, j + 1] + 1
        n_in = n_ring = 0
        s_in = s_ring = 0.0
        for i in range(h):
            for j in range(w):
                if d[i, j] == 0:
                    n_in += 1
                    s_in += img[r0 + i, c0 + j]
                elif d[i, j] <= ring_px and bg[r0 + i, c0 + j]:
                    n_ring += 1
                    s_ring += img[r0 + i, c0 + j]
        if n_ring < min_ring or n_in == 0:
            continue
        m_ring = s_ring / n_ring
        ss = 0.0
        for i in range(h):
            for j in range(w):
                if 0 < d[i, j] <= ring_px and bg[r0 + i, c0 + j]:
                    ss += (img[r0 + i, c0 + j] - m_ring) ** 2
        out[q] = abs(s_in / n_in - m_ring) / max(np.sqrt(ss / n_ring), 2.0)
    return out


def ring_contrast(seg: np.ndarray, ids: np.ndarray, img: np.ndarray, bg: np.ndarray, ring_px: int,
                  min_ring: int = 10) -> np.ndarray:
    """Return, per region id in ``ids``, |mean of ``img`` inside - mean over its ring| /
    max(ring std, 2): the ring is the ``bg`` pixels within ``ring_px`` 4-connected steps
    of the region (``ring_px`` iterations of a cross dilation); NaN where the region is
    absent or its ring holds fewer than ``min_ring`` pixels."""
    objs = ndi.find_objects(seg + 1)
    ids = np.asarray(ids, np.int64)
    boxes = np.zeros((ids.size, 4), np.int64)
    present = np.zeros(ids.size, bool)
    for q, r in enumerate(ids):
        sl = objs[r] if r < len(objs) else None
        if sl is None:
            continue
        present[q] = True
        boxes[q] = (max(sl[0].start - ring_px, 0), min(sl[0].stop + ring_px, seg.shape[0]),
                    max(sl[1].start - ring_px, 0), min(sl[1].stop + ring_px, seg.shape[1]))
    out = np.full(ids.size, np.nan)
    if present.any():
        out[present] = _ring_contrast(np.ascontiguousarray(seg), ids[present], boxes[present],
                                      np.ascontiguousarray(bg, dtype=np.bool_),
                                      np.ascontiguousarray(img, dtype=np.float64), int(ring_px), int(min_ring))
    return out
