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
   level form one region; its mode is the mean filtered value.
3. **Transitive closure.** Adjacent regions whose modes differ by less than ``hr/2``
   are fused. EDISON's loop stops after its first pass that fuses anything, so
   ``fusion_passes`` defaults to 1; more passes fuse gradients further.
4. **Prune.** Regions under ``min_region`` pixels are fused into the adjacent region
   with the closest mode, repeatedly.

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
def _filter_rows(img, hs, hr, r0, r1, speedup, bright, modes, done, visited):
    h, w = img.shape
    ihs = int(np.ceil(hs))
    hs2 = hs * hs
    hr2 = hr * hr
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
                lo_r = max(ir - ihs, 0)
                hi_r = min(ir + ihs, h - 1)
                lo_c = max(ic - ihs, 0)
                hi_c = min(ic + ihs, w - 1)
                sr = 0.0
                sc = 0.0
                sv = 0.0
                n = 0
                for i in range(lo_r, hi_r + 1):
                    dr = i - yr
                    dr2 = dr * dr
                    if dr2 >= hs2:
                        continue
                    for j in range(lo_c, hi_c + 1):
                        dc = j - yc
                        if dr2 + dc * dc >= hs2:
                            continue
                        v = float(img[i, j])
                        if (v - yv) * (v - yv) >= lim2:
                            continue
                        sr += i
                        sc += j
                        sv += v
                        n += 1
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
    """8-connected fill of pixels whose filtered values differ by < tol."""
    h, w = modes.shape
    labels = -np.ones((h, w), np.int32)
    stack = np.empty(h * w, np.int64)
    n = 0
    for r0 in range(h):
        for c0 in range(w):
            if labels[r0, c0] >= 0:
                continue
            labels[r0, c0] = n
            top = 0
            stack[0] = r0 * w + c0
            while top >= 0:
                p = stack[top]
                top -= 1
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
    return labels, n


@nb.njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@nb.njit(cache=True)
def _edges(labels):
    """Unique region-adjacency pairs (4-neighbourhood, as EDISON's BuildRAM)."""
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


def _unique_edges(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b = _edges(labels)
    if a.size == 0:
        return a, b
    key = np.unique(a * (int(labels.max()) + 1) + b)
    n = int(labels.max()) + 1
    return key // n, key % n


def _relabel(labels: np.ndarray, parent: np.ndarray) -> tuple[np.ndarray, int]:
    roots = _roots(parent)
    _, inverse = np.unique(roots, return_inverse=True)
    new = inverse.astype(np.int32)[labels]
    return new, int(inverse.max()) + 1 if inverse.size else 0


@nb.njit(cache=True)
def _roots(parent):
    out = np.empty_like(parent)
    for i in range(parent.size):
        out[i] = _find(parent, i)
    return out


@nb.njit(cache=True)
def _fuse_close(a, b, modes, thresh, parent):
    merged = 0
    for k in range(a.size):
        if abs(modes[a[k]] - modes[b[k]]) < thresh:
            ra = _find(parent, a[k])
            rb = _find(parent, b[k])
            if ra != rb:
                if ra < rb:
                    parent[rb] = ra
                else:
                    parent[ra] = rb
                merged += 1
    return merged


@nb.njit(cache=True)
def _prune_pass(a, b, modes, counts, min_region, parent):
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
            ra = _find(parent, i)
            rb = _find(parent, best[i])
            if ra != rb:
                if ra < rb:
                    parent[rb] = ra
                else:
                    parent[ra] = rb
                merged += 1
    return merged


def _region_modes(labels: np.ndarray, values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    counts = np.bincount(labels.ravel(), minlength=n).astype(np.int64)
    sums = np.bincount(labels.ravel(), weights=values.ravel().astype(np.float64), minlength=n)
    return sums / np.maximum(counts, 1), counts


def mean_shift_filter(img8: np.ndarray, spatial_radius: float = 7.0, range_radius: float = 6.5,
                      speedup: bool = True, bright_quirk: bool = True) -> np.ndarray:
    """Return the mean-shift filtered image (float32 grey value of each pixel's mode).

    Rows are cut into strips of ``STRIP_ROWS`` processed in parallel; a strip's
    basin-of-attraction shortcuts only use modes found inside the strip, so the result
    depends neither on thread timing nor on the number of threads.
    """
    img = np.ascontiguousarray(img8, dtype=np.float32)
    strips = max(1, -(-img.shape[0] // STRIP_ROWS))
    return _filter(img, float(spatial_radius), float(range_radius), bool(speedup), bool(bright_quirk), strips)


def segment(img8: np.ndarray, spatial_radius: float = 7.0, range_radius: float = 6.5,
            min_region: int = 50, speedup: bool = True, bright_quirk: bool = True,
            fusion_passes: int = 1) -> np.ndarray:
    """Segment a grey image; return int32 labels ``0..n-1`` (see the module docstring)."""
    if img8.ndim != 2 or img8.size == 0:
        raise ValueError(f"mean shift needs a non-empty 2-D image, got shape {img8.shape}")
    filtered = mean_shift_filter(img8, spatial_radius, range_radius, speedup, bright_quirk)
    labels, n = _connect(filtered, 1.0)
    for _ in range(fusion_passes):
        modes, _ = _region_modes(labels, filtered, n)
        a, b = _unique_edges(labels)
        parent = np.arange(n, dtype=np.int64)
        if _fuse_close(a, b, modes, 0.5 * range_radius, parent) == 0:
            break
        labels, n = _relabel(labels, parent)
    # prune small regions into the closest-mode neighbour until none is left
    for _ in range(100):
        modes, counts = _region_modes(labels, filtered, n)
        if n <= 1 or counts.min() >= min_region:
            break
        a, b = _unique_edges(labels)
        parent = np.arange(n, dtype=np.int64)
        if _prune_pass(a, b, modes, counts, int(min_region), parent) == 0:
            break
        labels, n = _relabel(labels, parent)
    return _raster_order(labels)


def _raster_order(labels: np.ndarray) -> np.ndarray:
    flat = labels.ravel()
    _, first = np.unique(flat, return_index=True)
    order = np.argsort(np.argsort(first))
    return order.astype(np.int32)[labels]
