"""Counting each rock and each piece of ground once across overlapping scenes.

A rover takes many frames of one site — the positions of a Navcam panorama overlap,
and after a short drive the next frames see the same ground again — so a plain sum
over scenes counts the rocks and the area of the overlaps twice. Within one site (same
``mission``, ``site`` and ``site_frame``) the rocks' ``site_x_m`` / ``site_y_m`` and the
scenes' ``coverage_cells`` share one fixed frame, and:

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

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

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
    ``site_x_m``, ``site_y_m`` (m), ``diameter_m`` (m) and ``range_m`` (m).
    """
    out = pd.Series([None] * len(rocks), index=rocks.index, dtype=object)
    usable = rocks["site"].notna() & rocks["site_frame"].notna() & rocks["site_x_m"].notna() \
        & rocks["site_y_m"].notna() & (rocks["diameter_m"] > 0)
    for _, g in rocks[usable].groupby(SITE_KEY, dropna=False, sort=False):
        if g["scene_id"].nunique() < 2:
            continue
        g = g.sort_values(["range_m", "rock_id"], na_position="last")
        xy = g[["site_x_m", "site_y_m"]].to_numpy(float)
        d = g["diameter_m"].to_numpy(float)
        scene = g["scene_id"].to_numpy()
        ids = g["rock_id"].to_numpy()
        tree = cKDTree(xy)
        taken = np.zeros(len(g), bool)
        reach = p.match_fraction * d.max() + p.match_min_m
        for i in range(len(g)):
            if taken[i]:
                continue
            best: dict[str, tuple[float, int]] = {}
            for j in tree.query_ball_point(xy[i], reach):
                if j == i or taken[j] or scene[j] == scene[i]:
                    continue
                dist = float(np.hypot(*(xy[j] - xy[i])))
                if dist > p.match_fraction * max(d[i], d[j]) + p.match_min_m:
                    continue
                if max(d[i], d[j]) > p.max_size_ratio * min(d[i], d[j]):
                    continue
                if scene[j] not in best or dist < best[scene[j]][0]:
                    best[scene[j]] = (dist, j)
            for _, j in best.values():
                taken[j] = True
                out.loc[g.index[j]] = ids[i]
    return out


def union_area(scenes: pd.DataFrame) -> float:
    """Return the imaged area (m^2) of ``scenes`` with overlapping ground counted once.

    ``scenes`` needs ``imaged_area_m2``, ``mission``, ``site``, ``site_frame``,
    ``coverage_cell_m`` and ``coverage_cells`` (see the module docstring)."""
    scenes = scenes[scenes["imaged_area_m2"].notna()]
    has = scenes["coverage_cells"].notna() & scenes["site_frame"].notna()
    total = float(scenes.loc[~has, "imaged_area_m2"].sum())
    for _, g in scenes[has].groupby(SITE_KEY + ["coverage_cell_m"], dropna=False, sort=False):
        cells = [np.asarray(c, np.int64) for c in g["coverage_cells"]]
        n_all = sum(len(c) for c in cells)
        area = float(g["imaged_area_m2"].sum())
        total += area * (len(np.unique(np.concatenate(cells))) / n_all if n_all else 1.0)
    return total
