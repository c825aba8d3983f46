"""Counting each rock and each piece of ground once across overlapping scenes.

A rover takes many frames of one site — the positions of a Navcam panorama overlap,
and after a short drive the next frames see the same ground again — so a plain sum
over scenes counts the rocks and the area of the overlaps twice. Within one site (same
``mission``, ``site`` and ``site_frame``) the rocks' ``site_x_m`` / ``site_y_m`` and the
scenes' coverage cells (``rockcat.catalog.coverage``) share one fixed frame, and:

* **rocks**: a rock of another scene is the same rock when its site-frame centroid lies
  within ``match_fraction`` x the larger diameter + ``match_min_m`` horizontally (the
  visible-surface centroids of one rock seen from two sides differ by up to about
  half its diameter, and the rover's position within a site by centimetres to
  decimetres) and the diameters agree within a factor ``max_size_ratio``. The
  observation nearest its camera is kept (its size is measured best); from every
  other scene at most the nearest matching rock is its duplicate.
* **area**: the site's imaged area is the sum of its scenes' ``imaged_area_m2`` times
  the share of their coverage cells that are distinct (the union of the cells over
  their total), so frames that do not overlap keep their sum exactly.

Rocks without site coordinates or a site index and scenes without coverage (image-only
scenes, parts written before catalogue schema 3) are counted as they are. TOF rocks
have no site index: a pile's world frame outlives the pile, which the machine digs
between captures, so nearby boulders of two captures need not be one boulder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import pandas as pd

from rockcat.catalog.coverage import scene_areas, union_cells

SITE_KEY = ["mission", "site", "site_frame"]


@dataclass(frozen=True)
class MatchParams:
    """When two rocks of different scenes of one site are one rock."""

    match_fraction: float = 0.5  # of the larger diameter
    match_min_m: float = 0.1  # added to it: localisation within a site (m)
    max_size_ratio: float = 1.5  # larger / smaller diameter at most


def duplicate_of(rocks: pd.DataFrame, p: MatchParams = MatchParams()) -> pd.Series:
    """Return, for every rock (index of ``rocks``), the ``rock_id`` of the observation it
    duplicates, or ``None`` for a rock counted as itself.

    ``rocks`` needs ``rock_id``, ``scene_id``, ``mission``, ``site``, ``site_frame``,
    ``site_x_m``, ``site_y_m`` (m), ``diameter_m`` (m) and ``range_m`` (m). Rocks are
    taken nearest their camera first (ties by ``rock_id``); each keeps itself and
    claims, from every other scene, its nearest matching rock not taken before.
    """
    usable = (rocks["site"].notna() & rocks["site_frame"].notna()).to_numpy()
    site = rocks.groupby(SITE_KEY, dropna=False, sort=False).ngroup().to_numpy()
    owner = claims(site, pd.factorize(rocks["scene_id"])[0], rocks["site_x_m"].to_numpy(float),
                   rocks["site_y_m"].to_numpy(float), rocks["diameter_m"].to_numpy(float),
                   rocks["range_m"].to_numpy(float), usable, p,
                   tiebreak=rocks["rock_id"].rank(method="first").to_numpy())
    ids = rocks["rock_id"].to_numpy(object)
    out = np.full(len(rocks), None, dtype=object)
    out[owner >= 0] = ids[owner[owner >= 0]]
    return pd.Series(out, index=rocks.index, dtype=object)


def claims(site: np.ndarray, scene: np.ndarray, x: np.ndarray, y: np.ndarray, d: np.ndarray,
           rng: np.ndarray, usable: np.ndarray, p: MatchParams = MatchParams(),
           tiebreak: np.ndarray | None = None) -> np.ndarray:
    """The matching behind ``duplicate_of`` on arrays, one entry per rock: integer codes
    of its site group (``SITE_KEY``) and scene, site-frame ``x``, ``y`` (m), diameter
    ``d`` (m), range ``rng`` (m, the order rocks are taken in; ``tiebreak`` orders equal
    ranges, else their position) and whether it can be matched at all. Returns, per
    rock, the position of the rock it duplicates, or -1."""
    n = len(d)
    owner = np.full(n, -1, np.int64)
    idx = np.flatnonzero(usable & np.isfinite(x) & np.isfinite(y) & (d > 0))
    if idx.size < 2:
        return owner
    reach = p.match_fraction * d[idx] + p.match_min_m  # a pair matches within the larger reach
    cell = float(np.quantile(reach, 0.99))  # grid cell: most rocks search their 3 x 3 cells
    cx = np.floor(x[idx] / cell).astype(np.int64)
    cy = np.floor(y[idx] / cell).astype(np.int64)
    g = site[idx].astype(np.int64)
    ny = int(cy.max() - cy.min()) + 3
    nx = int(cx.max() - cx.min()) + 3
    key = ((g - g.min()) * nx + (cx - cx.min() + 1)) * ny + (cy - cy.min() + 1)
    order = np.argsort(key, kind="stable")  # work in grid order: neighbours near in memory
    idx, key, reach = idx[order], key[order], reach[order]
    tie = (np.arange(n) if tiebreak is None else np.asarray(tiebreak))[idx]
    rank = np.empty(idx.size, np.int64)
    rank[np.lexsort((tie, np.where(np.isnan(rng[idx]), np.inf, rng[idx])))] = np.arange(idx.size)
    cells, first = np.unique(key, return_index=True)
    indptr, nbr = _match_lists(x[idx], y[idx], d[idx], reach, scene[idx], rank, key, cells,
                               np.append(first, idx.size), cell, ny, p.max_size_ratio)
    local = _claim(indptr, nbr, pd.factorize(scene[idx])[0], rank, np.argsort(rank))
    owner[idx[local >= 0]] = idx[local[local >= 0]]
    return owner


@nb.njit(cache=True)
def _match_lists(x, y, d, reach, scene, rank, key, cells, first, cell, ny, max_ratio):
    """Return every rock's matches as CSR (``indptr``, ``nbr``), each list nearest first
    (ties by rank). Rocks are in grid order (``key``: site, x cell, y cell; ``cells``
    the distinct keys, ``first`` where each begins); a rock searches the cells within
    its ``reach`` (m), and a pair is taken from the rock of the larger reach (the other
    by index on a tie). A pair matches when its rocks are of two scenes, lie within the
    larger reach and their diameters agree within ``max_ratio``."""
    n = d.size
    pi = np.empty(max(n, 16), np.int64)  # matching pairs, grown by doubling
    pj = np.empty(max(n, 16), np.int64)
    pw = np.empty(max(n, 16))
    m = 0
    for i in range(n):
        k = int(np.ceil(reach[i] / cell))
        for dx in range(-k, k + 1):
            lo = key[i] + dx * ny - k  # the cells of one column are consecutive keys
            at = np.searchsorted(cells, lo)
            while at < cells.size and cells[at] <= lo + 2 * k:
                for j in range(first[at], first[at + 1]):
                    if j == i or reach[j] > reach[i] or (reach[j] == reach[i] and j < i):
                        continue  # the pair is j's to take
                    if scene[i] == scene[j] or max(d[i], d[j]) > max_ratio * min(d[i], d[j]):
                        continue
                    dist = np.hypot(x[i] - x[j], y[i] - y[j])
                    if dist > reach[i]:
                        continue
                    if m == pi.size:
                        pi, pj, pw = _grown(pi), _grown(pj), _grown(pw)
                    pi[m], pj[m], pw[m] = i, j, dist
                    m += 1
                at += 1
    indptr = np.zeros(n + 1, np.int64)
    for q in range(m):
        indptr[pi[q] + 1] += 1
        indptr[pj[q] + 1] += 1
    for r in range(n):
        indptr[r + 1] += indptr[r]
    fill = indptr[:-1].copy()
    nbr = np.empty(indptr[n], np.int64)
    w = np.empty(indptr[n])
    for q in range(m):
        i, j = pi[q], pj[q]
        nbr[fill[i]], w[fill[i]] = j, pw[q]
        fill[i] += 1
        nbr[fill[j]], w[fill[j]] = i, pw[q]
        fill[j] += 1
    for r in range(n):  # insertion sort of each short list by (distance, rank)
        for q0 in range(indptr[r] + 1, indptr[r + 1]):
            bv, wv = nbr[q0], w[q0]
            q = q0 - 1
            while q >= indptr[r] and (w[q] > wv or (w[q] == wv and rank[nbr[q]] > rank[bv])):
                nbr[q + 1] = nbr[q]
                w[q + 1] = w[q]
                q -= 1
            nbr[q + 1] = bv
            w[q + 1] = wv
    return indptr, nbr


@nb.njit(cache=True)
def _grown(a):
    """Return ``a`` copied into an array twice its length."""
    out = np.empty(2 * a.size, a.dtype)
    out[: a.size] = a
    return out


@nb.njit(cache=True)
def _claim(indptr, nbr, scene, rank, order):
    """Greedy claims over the match lists (CSR ``indptr`` / ``nbr``, each list nearest
    first): in ``order`` (increasing ``rank``: nearest its camera first) every unclaimed
    rock keeps itself and claims, per other scene, the first rock of its list not taken
    before it (kept or claimed). Returns the claiming rock's index per rock, -1 for a
    rock counted as itself."""
    n = indptr.size - 1
    owner = np.full(n, -1, np.int64)
    seen = np.full(scene.max() + 1, -1, np.int64)  # the scene's last claimer
    for i in order:
        if owner[i] >= 0:
            continue
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            if rank[j] < rank[i] or owner[j] >= 0:
                continue  # a rock taken before i keeps itself or is claimed already
            if seen[scene[j]] == i:
                continue  # a nearer rock of that scene is already claimed by i
            seen[scene[j]] = i
            owner[j] = i
    return owner


def union_area(scenes: pd.DataFrame, bands: tuple[int, int] | None = None) -> float:
    """Return the imaged area (m^2) of ``scenes`` with overlapping ground counted once;
    with ``bands`` = (first, end), only the ground of range bands first <= b < end
    (``rockcat.catalog.coverage.RANGE_BAND_M``).

    ``scenes`` needs ``imaged_area_m2``, ``mission``, ``site``, ``site_frame``,
    ``coverage_cell_m``, ``coverage_starts`` and ``coverage_lengths`` (see the module
    docstring), and with ``bands`` ``area_by_range_m2`` (not null) and
    ``coverage_bands``."""
    scenes = scenes[scenes["imaged_area_m2"].notna()]
    areas = scene_areas(scenes["imaged_area_m2"].to_numpy(float),
                        scenes["area_by_range_m2"] if bands is not None else None, bands)
    has = scenes["coverage_starts"].notna() & scenes["site_frame"].notna() & scenes["site"].notna()
    if bands is not None:
        has &= scenes["coverage_bands"].notna()
    has = has.to_numpy()
    total = float(areas[~has].sum())
    scenes = scenes.assign(_area=areas)
    for _, g in scenes[has].groupby(SITE_KEY + ["coverage_cell_m"], dropna=False, sort=False):
        lengths = np.concatenate([np.asarray(v, np.int64) for v in g["coverage_lengths"]])
        starts = np.concatenate([np.asarray(v, np.int64) for v in g["coverage_starts"]])
        if bands is not None:
            b = np.concatenate([np.asarray(v, np.int64) for v in g["coverage_bands"]])
            inside = (b >= bands[0]) & (b < bands[1])
            starts, lengths = starts[inside], lengths[inside]
        n_all = int(lengths.sum())
        total += float(g["_area"].sum()) * (union_cells(starts, lengths) / n_all if n_all else 1.0)
    return total
