"""A metric ground model of the whole scene: local planes on a grid in metres.

The paper fits a ground plane only inside the expanded rectangle of an image object.
Rocks that mean shift merged into the background, or that fill their own rectangle
(a boulder a metre from the camera covers 100,000 pixels), are never seen against the
ground that way. This module models the ground everywhere, in the ground's own units:

1. **Cells.** The valid XYZ points are binned into square cells of ``cell_m`` on the
   X-Y plane; a cell holds the mean X, Y and Z of its points. Each cell then counts
   once in a fit, whatever the pixel density — near the camera a square metre holds
   10^5 pixels, at 15 m a few hundred.
2. **Local planes.** On nodes every ``step_m``, Z = A X + B Y + C is fitted to the
   cells of the ``window_m`` square around the node, then refitted three times on the
   cells under the plane (Di et al.'s rule, Z down) and moved to the ground level:
   the mode (half-sample mode) of the cells' heights up to their median — the ground
   is the lowest dense level even where a field of touching rocks covers more than
   half of a window, where a median is not. Windows several times larger than a rock keep
   rocks a minority of the cells, and the planes follow slopes window by window.
3. **Two scales.** A window under about twice a rock's width lets the ground level
   stand on the rock; a window large enough for every rock cuts across the soil's
   undulations between rocks. So a second, coarser set of planes (``coarse_window_m``)
   is fitted on the same nodes, and wherever the fine ground stands more than
   ``max_rise_m`` above the coarse one — a rock's minimum relief (Di et al.'s 5 cm)
   — the node takes the coarse plane: the fine model follows the soil, the coarse
   one keeps the boulders.
4. **Heights.** Every pixel's height above the ground is its perpendicular distance
   to each of the four surrounding nodes' planes, blended bilinearly in X-Y, so the
   ground surface is continuous.
5. **Noise.** Stereo range error grows with range; the scene's own noise is measured
   per range bin from the ground's lower side — 1.4826 x the median depth of the
   heights below their mode (or below the model's datum, where the mode lies under
   it), since rocks only ever lie above the ground — smoothed over three bins.

Returns heights in metres (positive above the ground, NaN where there is no XYZ or
no fitted plane) and the noise in metres per pixel.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields

import numba as nb
import numpy as np

from rockcat.plugins.rover.ground import plane_lsq, refit_under


@dataclass(frozen=True)
class GroundModel:
    """Heights above the modelled ground and noise, both (rows, cols) float32 metres."""

    height_m: np.ndarray
    noise_m: np.ndarray


@nb.njit(cache=True)
def _cells(xyz, use, x0, y0, cell, nx, ny):
    """Mean X, Y, Z and point count per X-Y cell."""
    sx = np.zeros((ny, nx))
    sy = np.zeros((ny, nx))
    sz = np.zeros((ny, nx))
    cnt = np.zeros((ny, nx), np.int64)
    h, w = use.shape
    for r in range(h):
        for c in range(w):
            if not use[r, c]:
                continue
            i = int((xyz[r, c, 1] - y0) / cell)
            j = int((xyz[r, c, 0] - x0) / cell)
            if 0 <= i < ny and 0 <= j < nx:
                sx[i, j] += xyz[r, c, 0]
                sy[i, j] += xyz[r, c, 1]
                sz[i, j] += xyz[r, c, 2]
                cnt[i, j] += 1
    for i in range(ny):
        for j in range(nx):
            if cnt[i, j] > 0:
                sx[i, j] /= cnt[i, j]
                sy[i, j] /= cnt[i, j]
                sz[i, j] /= cnt[i, j]
    return sx, sy, sz, cnt


@nb.njit(cache=True)
def _half_sample_mode(x):
    """Robust mode of a sample (Bickel & Fruehwirth's half-sample mode): repeatedly
    keep the half of the sorted values with the smallest range. The ground is the
    densest level even where rocks cover more than half of the points."""
    x = np.sort(x)
    lo = 0
    n = x.size
    while n > 3:
        half = (n + 1) // 2
        best = np.inf
        bi = lo
        for i in range(lo, lo + n - half + 1):
            wdt = x[i + half - 1] - x[i]
            if wdt < best:
                best = wdt
                bi = i
        lo = bi
        n = half
    if n == 3:
        if x[lo + 1] - x[lo] < x[lo + 2] - x[lo + 1]:
            return 0.5 * (x[lo] + x[lo + 1])
        if x[lo + 1] - x[lo] > x[lo + 2] - x[lo + 1]:
            return 0.5 * (x[lo + 1] + x[lo + 2])
        return x[lo + 1]
    return x[lo:lo + n].mean()


@nb.njit(cache=True)
def _ground_mode(h):
    """The ground level of heights: the half-sample mode of the values up to their
    median. The ground is the lowest dense level (rocks only ever lie above it), so
    a flat rock top, however dense, is never taken for it."""
    return _half_sample_mode(h[h <= np.median(h)])


@nb.njit(cache=True)
def _lower_sigma(h, level):
    """Noise (m) from the ground's lower side: 1.4826 x the median depth below
    ``level`` of the values under it (rocks only ever lie above the ground)."""
    d = level - h[h < level]
    if d.size < 5:
        return 0.0
    return 1.4826 * np.median(d)


@nb.njit(cache=True)
def _node_planes(sx, sy, sz, cnt, cells_per_step, half_cells, n_iy, n_ix, refits, min_cells):
    """Fit one plane per node; returns (n_iy, n_ix, 4) with A, B, C and 1/0 validity."""
    ny, nx = cnt.shape
    out = np.zeros((n_iy, n_ix, 4))
    cap = (2 * half_cells + 1) ** 2
    px = np.empty(cap)
    py = np.empty(cap)
    pz = np.empty(cap)
    qx = np.empty(cap)
    qy = np.empty(cap)
    qz = np.empty(cap)
    hh = np.empty(cap)
    for a in range(n_iy):
        for b in range(n_ix):
            ci = a * cells_per_step
            cj = b * cells_per_step
            m = 0
            for i in range(max(ci - half_cells, 0), min(ci + half_cells + 1, ny)):
                for j in range(max(cj - half_cells, 0), min(cj + half_cells + 1, nx)):
                    if cnt[i, j] > 0:
                        px[m] = sx[i, j]
                        py[m] = sy[i, j]
                        pz[m] = sz[i, j]
                        m += 1
            if m < min_cells:
                continue
            ok, pa, pb, pc = plane_lsq(px, py, pz, m)
            if not ok:
                continue
            pa, pb, pc = refit_under(px, py, pz, m, pa, pb, pc, refits, min_cells, qx, qy, qz)
            norm = np.sqrt(pa * pa + pb * pb + 1.0)
            for k in range(m):
                hh[k] = (pa * px[k] + pb * py[k] + pc - pz[k]) / norm
            med = _ground_mode(hh[:m])
            out[a, b, 0] = pa
            out[a, b, 1] = pb
            out[a, b, 2] = pc - med * norm  # datum: the ground level
            out[a, b, 3] = 1.0
    return out


@nb.njit(cache=True)
def _heights(xyz, use, planes, x0, y0, step):
    """Height of each pixel above the bilinear blend of the four nearest nodes' planes."""
    h, w = use.shape
    n_iy, n_ix = planes.shape[0], planes.shape[1]
    out = np.full((h, w), np.nan, np.float32)
    for r in range(h):
        for c in range(w):
            if not use[r, c]:
                continue
            x = xyz[r, c, 0]
            y = xyz[r, c, 1]
            z = xyz[r, c, 2]
            gy = (y - y0) / step
            gx = (x - x0) / step
            i0 = int(np.floor(gy))
            j0 = int(np.floor(gx))
            fy = gy - i0
            fx = gx - j0
            acc = 0.0
            wsum = 0.0
            for di in range(2):
                for dj in range(2):
                    i = i0 + di
                    j = j0 + dj
                    if i < 0 or i >= n_iy or j < 0 or j >= n_ix or planes[i, j, 3] == 0.0:
                        continue
                    wt = (fy if di else 1.0 - fy) * (fx if dj else 1.0 - fx)
                    if wt <= 0.0:
                        continue
                    pa = planes[i, j, 0]
                    pb = planes[i, j, 1]
                    pc = planes[i, j, 2]
                    acc += wt * (pa * x + pb * y + pc - z) / np.sqrt(pa * pa + pb * pb + 1.0)
                    wsum += wt
            if wsum > 0.0:
                out[r, c] = acc / wsum
    return out


def _ground_level(h: np.ndarray) -> float:
    """The ground level of a range bin's heights above the model (m): their ground mode,
    or the model's own datum (0) where the mode lies under it — noise measured below
    a level under the ground the thresholds apply to would miss part of its spread."""
    return max(0.0, float(_ground_mode(h)))


def _noise_by_range(height: np.ndarray, rng: np.ndarray, bin_m: float, min_px: int) -> np.ndarray:
    """Per-pixel noise (m): per range bin, the heights' spread below the ground level
    (``_ground_level``), smoothed over three bins; bins with too few pixels take the
    nearest measured bin's value."""
    ok = np.isfinite(height) & np.isfinite(rng)
    noise = np.full(height.shape, np.nan, np.float32)
    if not ok.any():
        return noise
    b = (rng[ok] / bin_m).astype(np.int64)
    hv = height[ok].astype(np.float64)
    nb_ = int(b.max()) + 1
    sig = np.full(nb_, np.nan)
    order = np.argsort(b, kind="stable")
    bs, hs = b[order], hv[order]
    edges = np.searchsorted(bs, np.arange(nb_ + 1))
    for k in range(nb_):
        seg = hs[edges[k]:edges[k + 1]]
        if seg.size >= min_px:
            sig[k] = _lower_sigma(seg, _ground_level(seg))
    if np.isnan(sig).all():
        sig[:] = _lower_sigma(hv, _ground_level(hv))
    idx = np.arange(nb_)
    good = ~np.isnan(sig)
    sig = np.interp(idx, idx[good], sig[good])
    padded = np.pad(sig, 1, mode="edge")
    sig = np.median(np.stack([padded[:-2], padded[1:-1], padded[2:]]), axis=0)
    noise[ok] = sig[b].astype(np.float32)
    return noise


def _half_cells(window_m: float, cell_m: float) -> int:
    """Cells either side of a node: the window is the nearest odd number of cells."""
    return max(int(round((window_m / cell_m - 1) / 2)), 1)


def _keep_boulders(planes: np.ndarray, coarse: np.ndarray, x0: float, y0: float, step: float,
                   max_rise_m: float) -> None:
    """Give the coarse plane to every node (in place) whose fine ground level stands
    more than ``max_rise_m`` above the coarse one at the node (Z down)."""
    n_iy, n_ix = planes.shape[:2]
    y, x = np.meshgrid(y0 + step * np.arange(n_iy), x0 + step * np.arange(n_ix), indexing="ij")
    z_fine = planes[..., 0] * x + planes[..., 1] * y + planes[..., 2]
    z_coarse = coarse[..., 0] * x + coarse[..., 1] * y + coarse[..., 2]
    on = (planes[..., 3] > 0) & (coarse[..., 3] > 0) & (z_coarse - z_fine > max_rise_m)
    planes[on] = coarse[on]


@dataclass(frozen=True)
class GroundParams:
    """The scene ground model's settings; the plane-fit stage's ``ground_*`` parameters
    take their defaults from here, and it passes its own (the paper's) ``refits`` and
    ``min_points``."""

    refits: int  # refits using only points under the plane
    min_cells: int  # cells needed for a node's fit
    window_m: float = 0.85  # side of a node's square (m; the nearest odd number of cells: 17)
    step_m: float = 0.25  # node spacing (m)
    cell_m: float = 0.05  # X-Y cell (m)
    noise_bin_m: float = 1.0  # range bins of the noise estimate (m)
    max_range_m: float = 40.0  # points farther are not modelled (m)
    coarse_window_m: float = 1.55  # the coarse scale's square (m; 31 cells; 0: one scale)
    max_rise_m: float = 0.05  # how far the fine ground may stand above the coarse (m)


#: the defaults of ``GroundParams`` by field name
GROUND_DEFAULTS = {f.name: f.default for f in fields(GroundParams) if f.default is not MISSING}


def ground_model(xyz: np.ndarray, use: np.ndarray, camera_c: np.ndarray, params: GroundParams) -> GroundModel:
    """Model the ground under every pixel of ``use`` within ``params.max_range_m`` of
    the camera (see the module docstring; the cells cover the points' X-Y bounding box,
    so a stray point kilometres away must not size the grid).

    ``xyz`` is (rows, cols, 3) in metres, Z down; ``camera_c`` the camera centre in the
    same frame (for ranges). Returns a :class:`GroundModel`.
    """
    p = params
    window_m, step_m, cell_m, refits, min_cells = p.window_m, p.step_m, p.cell_m, p.refits, p.min_cells
    noise_bin_m, max_range_m, coarse_window_m, max_rise_m = p.noise_bin_m, p.max_range_m, p.coarse_window_m, p.max_rise_m
    shape = use.shape
    rng = np.linalg.norm(np.asarray(xyz, np.float64) - np.asarray(camera_c, float), axis=-1)
    with np.errstate(invalid="ignore"):
        use = use & np.isfinite(xyz).all(axis=-1) & (rng <= max_range_m)
    if not use.any():
        empty = np.full(shape, np.nan, np.float32)
        return GroundModel(empty, empty.copy())
    pts = xyz[use]
    x0, y0 = float(pts[:, 0].min()), float(pts[:, 1].min())
    nx = int((pts[:, 0].max() - x0) / cell_m) + 1
    ny = int((pts[:, 1].max() - y0) / cell_m) + 1
    xyz64 = np.ascontiguousarray(xyz, dtype=np.float64)
    sx, sy, sz, cnt = _cells(xyz64, use, x0, y0, cell_m, nx, ny)
    per_step = max(int(round(step_m / cell_m)), 1)
    step = per_step * cell_m
    n_iy = (ny - 1) // per_step + 2
    n_ix = (nx - 1) // per_step + 2
    planes = _node_planes(sx, sy, sz, cnt, per_step, _half_cells(window_m, cell_m), n_iy, n_ix, refits, min_cells)
    if coarse_window_m > 0:
        coarse = _node_planes(sx, sy, sz, cnt, per_step, _half_cells(coarse_window_m, cell_m), n_iy, n_ix,
                              refits, min_cells)
        _keep_boulders(planes, coarse, x0, y0, step, max_rise_m)
    height = _heights(xyz64, use, planes, x0, y0, step)
    noise = _noise_by_range(height, rng, noise_bin_m, min_px=200)
    return GroundModel(height, noise)
