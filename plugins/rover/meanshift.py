"""Mean-shift segmentation of a grey image, behaving like EDISON's ``Segment``.

Steps (Comaniciu & Meer 2002; EDISON's msImageProcessor):

1. **Filter.** Every pixel starts a mean-shift trajectory in the joint domain
   (row, column, grey value) with a flat product kernel: a neighbour counts when its
   spatial distance is within ``hs`` pixels *and* its grey value within ``hr`` of the
   current estimate (Di et al. eq. 1-2); the pixel takes its mode's grey value.
   The trajectory stops when the squared shift (pixels and grey levels) is under 0.01
   or after 100 iterations (EDISON's EPSILON and LIMIT). With ``speedup`` (EDISON's
   high speed-up) the pixels a trajectory passes whose grey value is within
   ``sqrt(0.5) hr`` of the estimate take its mode, and a trajectory that enters a pixel
   whose mode is known adopts it. With ``bright_quirk`` (EDISON's behaviour, on by
   default for agreement with it) range distances count double where the estimate
   is above 80 - EDISON applies its LUV lightness rule to grey data too.
2. **Connect.** 8-connected pixels whose filtered values differ by less than 1 grey
   level form one region; its mode is its first pixel's filtered value (EDISON).
3. **Transitive closure.** Adjacent regions whose modes differ by less than ``hr/2``
   (``hr/4`` seen from a region whose mode is above 80, with ``bright_quirk``) are
   fused; a fused region's mode is the pixel-count-weighted mean of its parts. EDISON
   runs one pass, then repeats until a pass fuses something (at most 10 more), which
   is two fusing passes: ``fusion_passes`` defaults to 2.
4. **Prune.** Regions under ``min_region`` pixels are fused into the adjacent region
   with the closest mode; repeated until none is left. All of 3-4 works on the
   region-adjacency graph; the label image is rewritten once at the end.

Returns labels ``0..n-1`` (int32) in raster order of first appearance.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_EPS2 = 0.01  # squared shift (pixels and grey levels) below which a trajectory stops
_MAX_ITER = 100  # EDISON's LIMIT
_BASIN = 0.5  # EDISON's TC_DIST_FACTOR: squared normalised range distance for the basin
STRIP_ROWS = 32  # rows per parallel strip (fixed: results do not depend on the thread count)


@nb.njit(cache=True, nogil=True)
def _window_sums(img, yr, yc, yv, hs2, lim2, ihs, dc2):
    """Sums of row, column, grey and count over the joint window at (yr, yc, yv) of the
    8-bit image ``img`` (``dc2``: scratch for the window's squared column offsets).

    The spatial disc is walked as one exact column interval per row (its squared
    column offsets computed once per window) and the range window is one exact
    interval of grey levels, so the inner loop adds integers only
    (branch-free; LLVM vectorises it). Sums of integers are exact in any order, so the
    result is the float64 sum of the same pixels.
    """
    h, w = img.shape
    ir = int(yr + 0.5)
    ic = int(yc + 0.5)
    lo_r = max(ir - ihs, 0)
    hi_r = min(ir + ihs, h - 1)
    lo_c = max(ic - ihs, 0)
    hi_c = min(ic + ihs, w - 1)
    # the grey levels in the range window, as an integer interval (exact: the same test)
    r = np.sqrt(lim2)
    vlo = int(np.ceil(yv - r))
    while (vlo - yv) * (vlo - yv) >= lim2 and vlo <= 255:
        vlo += 1
    while (vlo - 1 - yv) * (vlo - 1 - yv) < lim2:
        vlo -= 1
    vhi = int(np.floor(yv + r))
    while vhi >= vlo and (vhi - yv) * (vhi - yv) >= lim2:
        vhi -= 1
    while (vhi + 1 - yv) * (vhi + 1 - yv) < lim2:
        vhi += 1
    sr = 0
    sc = 0
    sv = 0
    n = 0
    for j in range(lo_c, hi_c + 1):
        dc2[j - lo_c] = (j - yc) * (j - yc)
    for i in range(lo_r, hi_r + 1):
        dr = i - yr
        dr2 = dr * dr
        if dr2 >= hs2:
            continue
        # the disc's columns on this row: one interval (the offsets fall, then rise)
        jlo = lo_c
        while jlo <= hi_c and dr2 + dc2[jlo - lo_c] >= hs2:
            jlo += 1
        jhi = hi_c
        while jhi >= jlo and dr2 + dc2[jhi - lo_c] >= hs2:
            jhi -= 1
        rc = 0
        rv = 0
        rn = 0
        for j in range(jlo, jhi + 1):
            v = np.int32(img[i, j])
            m = np.int32((v >= vlo) & (v <= vhi))
            rn += m
            rc += j * m
            rv += v * m
        n += rn
        sr += i * rn
        sc += rc
        sv += rv
    return float(sr), float(sc), float(sv), n


@nb.njit(cache=True, nogil=True)
def _filter_rows(img, hs, hr, r0, r1, speedup, bright, modes, done, visited):
    h, w = img.shape
    ihs = int(np.ceil(hs))
    hs2 = hs * hs
    hr2 = hr * hr
    dc2 = np.empty(2 * ihs + 1)  # squared column offsets of a window (scratch)
    for r in range(r0, r1):
        for c in range(w):
            if done[r, c] != 0:
                continue
            yr = float(r)
            yc = float(c)
            yv = float(img[r, c])
            nvis = 0
            for it in range(_MAX_ITER):
                ir = int(yr + 0.5)
                ic = int(yc + 0.5)
                if speedup and it > 0 and (ir != r or ic != c) and r0 <= ir < r1:
                    dv = float(img[ir, ic]) - yv
                    if dv * dv < _BASIN * hr2:
                        if done[ir, ic] == 1:
                            yv = modes[ir, ic]
                            break
                        if done[ir, ic] == 0 and nvis < visited.shape[0]:
                            visited[nvis] = ir * w + ic
                            nvis += 1
                            done[ir, ic] = 2  # claimed: takes this trajectory's mode
                # range window: EDISON doubles range distances above 80 (bright quirk)
                lim2 = hr2 * 0.25 if (bright and yv > 80.0) else hr2
                sr, sc, sv, n = _window_sums(img, yr, yc, yv, hs2, lim2, ihs, dc2)
                if n == 0:
                    break
                nr = sr / n
                nc = sc / n
                nv = sv / n
                shift = (nr - yr) ** 2 + (nc - yc) ** 2 + (nv - yv) ** 2
                yr = nr
                yc = nc
                yv = nv
                if shift < _EPS2:
                    break
            modes[r, c] = yv
            done[r, c] = 1
            for k in range(nvis):
                p = visited[k]
                modes[p // w, p % w] = yv
                done[p // w, p % w] = 1


@nb.njit(parallel=True, cache=True)
def _filter(img, hs, hr, speedup, bright, nstrips):
    h, w = img.shape
    modes = np.empty((h, w), np.float32)
    done = np.zeros((h, w), np.uint8)  # 0 open, 1 mode known, 2 claimed by a trajectory
    bounds = np.linspace(0, h, nstrips + 1).astype(np.int64)
    for s in nb.prange(nstrips):
        visited = np.empty(_MAX_ITER, np.int64)
        _filter_rows(img, hs, hr, bounds[s], bounds[s + 1], speedup, bright, modes, done, visited)
    return modes


@nb.njit(cache=True)
def _connect(modes, tol):
    """8-connected fill of pixels whose filtered values differ by < tol.

    Returns labels (raster order of each region's first pixel), the region count, each
    region's mode (its first pixel's filtered value, as EDISON's Connect) and pixel counts.
    """
    h, w = modes.shape
    labels = -np.ones((h, w), np.int32)
    stack = np.empty(h * w, np.int64)
    seed = np.empty(h * w, np.float64)
    counts = np.zeros(h * w, np.int64)
    n = 0
    for r0 in range(h):
        for c0 in range(w):
            if labels[r0, c0] >= 0:
                continue
            labels[r0, c0] = n
            seed[n] = modes[r0, c0]
            top = 0
            stack[0] = r0 * w + c0
            while top >= 0:
                p = stack[top]
                top -= 1
                counts[n] += 1
                r = p // w
                c = p % w
                v = modes[r, c]
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        rr = r + dr
                        cc = c + dc
                        if rr < 0 or rr >= h or cc < 0 or cc >= w or labels[rr, cc] >= 0:
                            continue
                        if abs(modes[rr, cc] - v) < tol:
                            labels[rr, cc] = n
                            top += 1
                            stack[top] = rr * w + cc
            n += 1
    return labels, n, seed[:n].copy(), counts[:n].copy()


@nb.njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@nb.njit(cache=True)
def _union(parent, i, j):
    """Join the sets of i and j, the smaller root becoming the parent (EDISON); 1 if joined."""
    ri = _find(parent, i)
    rj = _find(parent, j)
    if ri == rj:
        return 0
    if ri < rj:
        parent[rj] = ri
    else:
        parent[ri] = rj
    return 1


@nb.njit(cache=True)
def _edges(labels):
    """Region-adjacency pairs (4-neighbourhood, as EDISON's BuildRAM), with repeats."""
    h, w = labels.shape
    a = np.empty(2 * h * w, np.int64)
    b = np.empty(2 * h * w, np.int64)
    k = 0
    for r in range(h):
        for c in range(w):
            l0 = labels[r, c]
            if c + 1 < w and labels[r, c + 1] != l0:
                a[k] = min(l0, labels[r, c + 1])
                b[k] = max(l0, labels[r, c + 1])
                k += 1
            if r + 1 < h and labels[r + 1, c] != l0:
                a[k] = min(l0, labels[r + 1, c])
                b[k] = max(l0, labels[r + 1, c])
                k += 1
    return a[:k], b[:k]


@nb.njit(cache=True)
def _unique_pairs(a, b, n):
    """Unique (low, high) region pairs with low != high, grouped by low (O(pairs))."""
    start = np.zeros(n + 1, np.int64)
    for k in range(a.size):
        if a[k] != b[k]:
            start[min(a[k], b[k]) + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    his = np.empty(start[n], np.int64)
    for k in range(a.size):
        if a[k] != b[k]:
            lo = min(a[k], b[k])
            his[fill[lo]] = max(a[k], b[k])
            fill[lo] += 1
    mark = -np.ones(n, np.int64)
    out_a = np.empty(his.size, np.int64)
    out_b = np.empty(his.size, np.int64)
    m = 0
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            j = his[k]
            if mark[j] != i:
                mark[j] = i
                out_a[m] = i
                out_b[m] = j
                m += 1
    return out_a[:m], out_b[:m]


@nb.njit(cache=True)
def _closure_pass(a, b, modes, hr, bright, parent):
    """EDISON's TransitiveClosure test: join neighbours whose modes differ by < hr/2.

    EDISON's InWindow quarters the squared distance test of a region whose mode is
    above 80 (its LUV lightness rule, applied to grey data too); a pair joins when the
    test passes from either side. Returns the number of joins.
    """
    merged = 0
    for k in range(a.size):
        i = a[k]
        j = b[k]
        d = abs(modes[i] - modes[j])
        ti = 0.25 * hr if (bright and modes[i] > 80.0) else 0.5 * hr
        tj = 0.25 * hr if (bright and modes[j] > 80.0) else 0.5 * hr
        if d < ti or d < tj:
            merged += _union(parent, i, j)
    return merged


@nb.njit(cache=True)
def _prune_pass(a, b, modes, counts, min_region, parent):
    """Join every region under min_region pixels to its closest-mode neighbour."""
    n = counts.size
    best = -np.ones(n, np.int64)
    bestd = np.full(n, np.inf)
    for k in range(a.size):
        i = a[k]
        j = b[k]
        d = abs(modes[i] - modes[j])
        if counts[i] < min_region and d < bestd[i]:
            bestd[i] = d
            best[i] = j
        if counts[j] < min_region and d < bestd[j]:
            bestd[j] = d
            best[j] = i
    merged = 0
    for i in range(n):
        if best[i] >= 0:
            merged += _union(parent, i, best[i])
    return merged


@nb.njit(cache=True)
def _collapse(parent, modes, counts, a, b):
    """Apply a pass's joins at region level with EDISON's count-weighted mode update.

    Returns (old region -> new region map, modes, counts, adjacency a, b); new regions
    are numbered in the order of their smallest old member (the root), as EDISON does.
    """
    n = parent.size
    inv = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        r = _find(parent, i)
        if r == i:
            inv[i] = m
            m += 1
        else:
            inv[i] = inv[r]  # r < i: already numbered
    new_counts = np.zeros(m, np.int64)
    sums = np.zeros(m, np.float64)
    for i in range(n):
        new_counts[inv[i]] += counts[i]
        sums[inv[i]] += counts[i] * modes[i]
    new_modes = sums / new_counts
    a2 = np.empty(a.size, np.int64)
    b2 = np.empty(b.size, np.int64)
    for k in range(a.size):
        a2[k] = inv[a[k]]
        b2[k] = inv[b[k]]
    a2, b2 = _unique_pairs(a2, b2, m)
    return inv, new_modes, new_counts, a2, b2


def mean_shift_filter(img8: np.ndarray, spatial_radius: float = 7.0, range_radius: float = 6.5,
                      speedup: bool = True, bright_quirk: bool = True) -> np.ndarray:
    """Return the mean-shift filtered image (float32 grey value of each pixel's mode).

    Rows are cut into strips of ``STRIP_ROWS`` processed in parallel; a strip's
    basin-of-attraction shortcuts only use modes found inside the strip, so the result
    depends neither on thread timing nor on the number of threads.
    """
    if img8.dtype != np.uint8:
        raise TypeError(f"mean shift needs an 8-bit image (uint8), got {img8.dtype}")
    img = np.ascontiguousarray(img8)
    strips = max(1, -(-img.shape[0] // STRIP_ROWS))
    return _filter(img, float(spatial_radius), float(range_radius), bool(speedup), bool(bright_quirk), strips)


def segment(img8: np.ndarray, spatial_radius: float = 7.0, range_radius: float = 6.5,
            min_region: int = 50, speedup: bool = True, bright_quirk: bool = True,
            fusion_passes: int = 2) -> np.ndarray:
    """Segment a grey image; return int32 labels ``0..n-1`` (see the module docstring)."""
    if img8.ndim != 2 or img8.size == 0:
        raise ValueError(f"mean shift needs a non-empty 2-D image, got shape {img8.shape}")
    filtered = mean_shift_filter(img8, spatial_radius, range_radius, speedup, bright_quirk)
    labels, n, modes, counts = _connect(filtered, 1.0)
    a, b = _edges(labels)
    a, b = _unique_pairs(a, b, n)
    region = np.arange(n, dtype=np.int64)  # connected region -> current region
    for _ in range(fusion_passes):
        parent = np.arange(modes.size, dtype=np.int64)
        if _closure_pass(a, b, modes, float(range_radius), bool(bright_quirk), parent) == 0:
            break
        inv, modes, counts, a, b = _collapse(parent, modes, counts, a, b)
        region = inv[region]
    # prune small regions into the closest-mode neighbour until none is left
    while modes.size > 1 and counts.min() < min_region and a.size:
        parent = np.arange(modes.size, dtype=np.int64)
        if _prune_pass(a, b, modes, counts, int(min_region), parent) == 0:
            break
        inv, modes, counts, a, b = _collapse(parent, modes, counts, a, b)
        region = inv[region]
    return _raster_order(region.astype(np.int32)[labels])


@nb.njit(cache=True)
def first_seen_order(flat, size, start, skip_zero):
    """Return a lookup table (int32, ``size`` entries, -1 for values never seen) giving each
    value of ``flat`` (non-negative integers under ``size``) its rank in raster order of
    first appearance, counted from ``start``; with ``skip_zero`` 0 keeps -1 (one pass, no sort)."""
    lut = np.full(size, -1, np.int32)
    k = start
    for v in flat:
        if lut[v] < 0 and not (skip_zero and v == 0):
            lut[v] = k
            k += 1
    return lut


def _raster_order(labels: np.ndarray) -> np.ndarray:
    """Return ``labels`` (0..n-1, every value present) renumbered in raster order of first appearance."""
    flat = labels.ravel()
    return first_seen_order(flat, int(flat.max()) + 1, 0, False)[labels]
