"""Per-region statistics and adjacency over a label image (vectorised)."""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import ndimage as ndi

from rockcat.plugins.rover.meanshift import _edges, _unique_pairs, first_seen_order


@nb.njit(cache=True)
def _sums(flat, v, n):
    """Per label: count, sum and sum of squares of ``v`` (float64, in pixel order: the
    same sums ``np.bincount`` with weights forms, in one pass)."""
    size = max(n, flat.max() + 1) if flat.size else n
    cnt = np.zeros(size)
    s1 = np.zeros(size)
    s2 = np.zeros(size)
    for i in range(flat.size):
        x = np.float64(v[i])
        k = flat[i]
        cnt[k] += 1.0
        s1[k] += x
        s2[k] += x * x
    return cnt, s1, s2


def region_stats(labels: np.ndarray, values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (count, mean, std) of ``values`` per label ``0..n-1`` (at least ``n`` entries)."""
    cnt, s1, s2 = _sums(labels.ravel(), values.ravel(), n)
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
    if flat.size == 0:
        return np.zeros(mask_labels.shape, np.int32)
    lut = first_seen_order(flat, int(flat.max()) + 1, 1, True)
    lut[0] = 0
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


@nb.njit(cache=True)
def _row_tips(mask):
    """Return (pixel count, (m, 2) points x, y): the left / right and top / bottom tips of
    each row's two end pixels, taken as diamonds reaching half a pixel along rows and
    columns (the hull of a row's end diamonds holds the diamonds between them)."""
    h, w = mask.shape
    pts = np.empty((6 * h, 2))
    m = 0
    area = 0
    for i in range(h):
        lo = -1
        hi = -1
        for j in range(w):
            if mask[i, j]:
                area += 1
                if lo < 0:
                    lo = j
                hi = j
        if lo >= 0:
            for q in range(6):
                c = lo if q in (0, 2, 3) else hi
                pts[m, 0] = c + (-0.5 if q == 0 else 0.5 if q == 1 else 0.0)
                pts[m, 1] = i + (-0.5 if q in (2, 4) else 0.5 if q in (3, 5) else 0.0)
                m += 1
    return area, pts[:m]


@nb.njit(cache=True)
def _centres_in(v, h, w):
    """Return how many pixel centres of an ``h`` x ``w`` grid lie in or on the convex
    polygon ``v`` ((n, 2) vertices x, y in order)."""
    nv = v.shape[0]
    inside = 0
    for i in range(h):
        xmin = np.inf
        xmax = -np.inf
        for e in range(nv):
            xa, ya = v[e, 0], v[e, 1]
            xb, yb = v[(e + 1) % nv, 0], v[(e + 1) % nv, 1]
            if ya == i:
                xmin = min(xmin, xa)
                xmax = max(xmax, xa)
            if (ya - i) * (yb - i) < 0:
                x = xa + (i - ya) * (xb - xa) / (yb - ya)
                xmin = min(xmin, x)
                xmax = max(xmax, x)
        if xmin <= xmax:
            j0 = max(int(np.ceil(xmin - 1e-9)), 0)
            j1 = min(int(np.floor(xmax + 1e-9)), w - 1)
            if j1 >= j0:
                inside += j1 - j0 + 1
    return inside


def solidity(labels: np.ndarray) -> np.ndarray:
    """Return each label's solidity (float64, index 0..k; label 0 and absent labels 0): its
    pixel count over the pixels whose centres lie within the convex hull of its pixels
    (pixels as diamonds of half a pixel, as ``skimage.measure.regionprops`` counts
    ``area_convex``)."""
    from scipy.spatial import ConvexHull

    k = int(labels.max()) if labels.size else 0
    out = np.zeros(k + 1)
    for lab, sl in enumerate(ndi.find_objects(labels), start=1):
        if sl is not None:
            mask = labels[sl] == lab
            area, tips = _row_tips(mask)
            hull = ConvexHull(tips)  # 2-D: vertices in counter-clockwise order
            out[lab] = area / _centres_in(tips[hull.vertices], *mask.shape)
    return out
