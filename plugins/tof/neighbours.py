"""Neighbourhood kernels over point clouds: pairs within a radius, the oversize score,
voxel grids, Euclidean components (vectorised, or compiled over a neighbour graph)."""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def pairs_within(points: np.ndarray, radius: float | np.ndarray,
                 tree: cKDTree | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return (i, j) index arrays of all ordered pairs with |p_i - p_j| <= radius, i == j
    included (every point is its own neighbour); ``radius`` (m) one for all, or one per
    point, a pair then within the smaller of its two."""
    tree = tree or cKDTree(points)
    if np.ndim(radius):
        r = np.asarray(radius, float)
        pq = tree.query_pairs(float(r.max()) if len(r) else 0.0, output_type="ndarray")
        pq = pq[np.linalg.norm(points[pq[:, 0]] - points[pq[:, 1]], axis=1) <= np.minimum(r[pq[:, 0]], r[pq[:, 1]])]
    else:
        pq = tree.query_pairs(radius, output_type="ndarray")
    n = len(points)
    self_ = np.arange(n)
    i = np.concatenate([pq[:, 0], pq[:, 1], self_])
    j = np.concatenate([pq[:, 1], pq[:, 0], self_])
    return i.astype(np.int64), j.astype(np.int64)


_SUB = 2  # grid cells per radius: candidates come from a (2 * _SUB + 1)^3 block


@nb.njit(cache=True, nogil=True)
def _score_one(i, sp, sn, r2s, starts, nx, ny, nz, cx, cy, cz, out):
    """Scores of sorted point ``i`` for every squared radius in ``r2s`` (largest
    first): one pass over the candidate cells of the largest radius collects the
    neighbours and their squared distances; each radius then sums over its subset."""
    px, py, pz = sp[i, 0], sp[i, 1], sp[i, 2]
    total = 0
    for x in range(max(cx - _SUB, 0), min(cx + _SUB + 1, nx)):
        for y in range(max(cy - _SUB, 0), min(cy + _SUB + 1, ny)):
            base = (x * ny + y) * nz
            total += starts[base + min(cz + _SUB + 1, nz)] - starts[base + max(cz - _SUB, 0)]
    buf = np.empty(total, np.int64)
    dist2 = np.empty(total)
    cnt = 0
    r2max = r2s[0]
    for x in range(max(cx - _SUB, 0), min(cx + _SUB + 1, nx)):
        for y in range(max(cy - _SUB, 0), min(cy + _SUB + 1, ny)):
            base = (x * ny + y) * nz
            for k in range(starts[base + max(cz - _SUB, 0)], starts[base + min(cz + _SUB + 1, nz)]):
                ex = sp[k, 0] - px
                ey = sp[k, 1] - py
                ez = sp[k, 2] - pz
                d2 = ex * ex + ey * ey + ez * ez
                if d2 <= r2max:
                    buf[cnt] = k
                    dist2[cnt] = d2
                    cnt += 1
    for s in range(r2s.shape[0]):
        r2 = r2s[s]
        sx = 0.0
        sy = 0.0
        sz = 0.0
        m = 0
        for q in range(cnt):
            if dist2[q] <= r2:
                k = buf[q]
                sx += sp[k, 0]
                sy += sp[k, 1]
                sz += sp[k, 2]
                m += 1
        sx /= m
        sy /= m
        sz /= m
        acc = 0.0
        for q in range(cnt):
            if dist2[q] <= r2:
                k = buf[q]
                ox = sp[k, 0] - sx
                oy = sp[k, 1] - sy
                oz = sp[k, 2] - sz
                norm = np.sqrt(ox * ox + oy * oy + oz * oz)
                if norm > 1e-9:
                    acc += (sn[k, 0] * ox + sn[k, 1] * oy + sn[k, 2] * oz) / norm
        out[s, i] = acc


@nb.njit(parallel=True, cache=True)
def _score_grid(sp, sn, r2s, starts, dims, cells):
    """Scores (radius x point) of points ``sp`` sorted by grid cell (z fastest)."""
    n = sp.shape[0]
    out = np.empty((r2s.shape[0], n))
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in nb.prange(n):
        _score_one(i, sp, sn, r2s, starts, nx, ny, nz, cells[i, 0], cells[i, 1], cells[i, 2], out)
    return out


def oversize_scores(points: np.ndarray, normals: np.ndarray, radii) -> np.ndarray:
    """Return the oversize score (``oversize_score``) for several feature sizes at once,
    shape (len(radii), n), in one scan of the largest neighbourhood."""
    radii = np.asarray(sorted((float(r) for r in radii), reverse=True))
    pts = np.ascontiguousarray(points, dtype=np.float64)
    lo = pts.min(axis=0)
    cell = np.floor((pts - lo) / (radii[0] / _SUB)).astype(np.int64)
    dims = cell.max(axis=0) + 1
    if int(np.prod(dims)) > 8_000_000:  # very sparse cloud: vectorised pairs instead
        return np.stack([_score_pairs(points, normals, r) for r in radii])
    lin = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    order = np.argsort(lin, kind="stable")
    starts = np.searchsorted(lin[order], np.arange(int(np.prod(dims)) + 1))
    sp = np.ascontiguousarray(pts[order])
    sn = np.ascontiguousarray(np.asarray(normals, dtype=np.float64)[order])
    scores = _score_grid(sp, sn, radii * radii, starts, dims, np.ascontiguousarray(cell[order]))
    out = np.empty_like(scores)
    out[:, order] = scores
    return out


def oversize_score(points: np.ndarray, normals: np.ndarray, radius: float) -> np.ndarray:
    """Return the oversize score of every point for feature size ``radius`` (m).

    McKinnon & Marshall, Algorithm 1: the centroid c_i of the neighbours of p_i within
    ``radius``; the score is the sum over those neighbours of the cosine between the
    neighbour's normal n_j and its offset p_j - c_i. Convex bumps of about the feature
    size score high at their top, planes about zero, bowls negative. Compiled over a
    uniform grid of ``radius / 2`` cells (no pair list is built).
    """
    return oversize_scores(points, normals, [radius])[0]


def _score_pairs(points: np.ndarray, normals: np.ndarray, radius: float) -> np.ndarray:
    """The same score by vectorised neighbour pairs (for very sparse clouds)."""
    i, j = pairs_within(points, radius)
    n = len(points)
    cnt = np.bincount(i, minlength=n).astype(np.float64)
    cen = np.stack([np.bincount(i, weights=points[j, k], minlength=n) for k in range(3)], 1) / cnt[:, None]
    off = points[j] - cen[i]
    norm = np.linalg.norm(off, axis=1)
    cos = np.einsum("ij,ij->i", normals[j], off) / np.where(norm > 1e-9, norm, np.inf)
    return np.bincount(i, weights=cos, minlength=n)


def voxel_grid(points: np.ndarray, size: float, *extra: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Average points (and ``extra`` per-point arrays) per cubic voxel of ``size`` m.

    Returns (centroids, voxel index of each input point, averaged extras)."""
    keys = np.floor(points / size).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n = int(inverse.max()) + 1
    cnt = np.bincount(inverse, minlength=n).astype(np.float64)
    def mean(a):
        a2 = a.reshape(len(a), -1)
        out = np.stack([np.bincount(inverse, weights=a2[:, k], minlength=n) for k in range(a2.shape[1])], 1) / cnt[:, None]
        return out.reshape((n,) + a.shape[1:])
    return mean(points), inverse, [mean(e) for e in extra]


def components(points: np.ndarray, radius: float | np.ndarray, subset: np.ndarray) -> np.ndarray:
    """Return Euclidean component labels (0..k-1) of ``points[subset]`` linked within
    ``radius`` (m; or per point of ``points``, a pair linked within the smaller of its two)."""
    pts = points[subset]
    if len(pts) == 0:
        return np.zeros(0, np.int64)
    i, j = pairs_within(pts, np.asarray(radius, float)[subset] if np.ndim(radius) else radius)
    g = sparse.coo_matrix((np.ones(len(i), bool), (i, j)), shape=(len(pts), len(pts)))
    return connected_components(g, directed=False)[1]


@nb.njit(cache=True, nogil=True)
def graph_components(indptr: np.ndarray, indices: np.ndarray, subset: np.ndarray) -> np.ndarray:
    """Return component labels (0..k-1) of the nodes ``subset`` of a CSR neighbour graph,
    linked by its edges between them; labels in the order of each component's first
    node in ``subset`` (as ``components`` labels them)."""
    n = indptr.shape[0] - 1
    local = np.full(n, -1, np.int64)
    for k in range(subset.shape[0]):
        local[subset[k]] = k
    lab = np.full(subset.shape[0], -1, np.int64)
    queue = np.empty(subset.shape[0], np.int64)
    nlab = 0
    for start in range(subset.shape[0]):
        if lab[start] >= 0:
            continue
        lab[start] = nlab
        queue[0] = start
        head, tail = 0, 1
        while head < tail:
            a = subset[queue[head]]
            head += 1
            for e in range(indptr[a], indptr[a + 1]):
                b = local[indices[e]]
                if b >= 0 and lab[b] < 0:
                    lab[b] = nlab
                    queue[tail] = b
                    tail += 1
        nlab += 1
    return lab


@nb.njit(cache=True, nogil=True)
def graph_watershed(seed: int, score: np.ndarray, indptr: np.ndarray, indices: np.ndarray, blocked: np.ndarray,
                    max_rise: float) -> np.ndarray:
    """Return the nodes reached from ``seed`` (breadth first) by edges to unblocked nodes
    whose score rises by at most ``max_rise`` x |score| of the node stepped from."""
    seen = np.zeros(score.shape[0], np.bool_)
    seen[seed] = True
    out = np.empty(score.shape[0], np.int64)
    out[0] = seed
    head, tail = 0, 1
    while head < tail:
        a = out[head]
        head += 1
        lim = score[a] + max_rise * abs(score[a])
        for e in range(indptr[a], indptr[a + 1]):
            b = indices[e]
            if not seen[b] and not blocked[b] and score[b] <= lim:
                seen[b] = True
                out[tail] = b
                tail += 1
    return out[:tail].copy()


def concave_pairs(points: np.ndarray, normals: np.ndarray, i: np.ndarray, j: np.ndarray,
                  concavity_deg: float) -> np.ndarray:
    """Return whether each neighbour pair (``i``, ``j``) meets concavely: the normals
    converge along the line joining the points, (n_i - n_j) . (p_i - p_j) / |p_i - p_j|
    < -sin(concavity_deg) (the local convexity criterion of Stein et al., CVPR 2014)."""
    d = points[i] - points[j]
    length = np.linalg.norm(d, axis=1)
    conv = np.einsum("ij,ij->i", normals[i] - normals[j], d) / np.maximum(length, 1e-12)
    return (conv < -np.sin(np.radians(concavity_deg))) & (length > 0)


def concave_share(points: np.ndarray, normals: np.ndarray, link: float, concavity_deg: float) -> float:
    """Return the share of ``points`` with a neighbour within ``link`` (m) that it meets
    concavely (``concave_pairs``): near 0 on one convex object, the junctions between
    touching objects add to it."""
    if len(points) < 2:
        return 0.0
    i, j = pairs_within(points, link)
    crease = np.zeros(len(points), bool)
    crease[i[concave_pairs(points, normals, i, j, concavity_deg)]] = True
    return float(crease.mean())
