"""``tof/segment``: boulder candidates per feature size (McKinnon & Marshall sec. 4).

For each feature size (largest first), until ``max_objects`` candidates pass the
false-candidate test (mean score > ``count_sigma`` x the pile's score deviation; the
``tof/classify`` stage makes the final decision) or the seeds run out:

1. seed = the highest unflagged coarse point (along the world's up direction); a
   seed whose own score is not positive cannot top a boulder and is only flagged;
2. watershed over the score from the seed: a step to a neighbour within
   ``jump_voxels`` x the coarse voxel is allowed when the score rises by at most
   ``max_rise`` (10 %) of the current score's magnitude; visited points are flagged
   at this size — except (``release_beyond_creases``, ours) the convex points beyond
   the creases around the central cluster of step 4, and (since 1.3) those steps 5-7
   cut off the candidate, not within a link of what is left: at a large feature size
   the score is smooth across touching boulders, and a watershed from one ran on over
   its neighbour, which then could never seed its own candidate (a 0.98 m boulder in
   clear view was lost so: in the central cluster of the boulder beside it, then cut
   off by Algorithm 2, and never seeded);
3. boundary removal: points with a negative score at the small ``boundary_size_m``
   (concave creases between a boulder and the pile) leave the region — since 1.5
   (``boundary_sigma``, ours) a score under -0.3 x the pile's small-scale deviation: a
   flat face scores 0 plus what the range noise adds, under 0 about as often as over
   it, and the paper's rule took half of a flat face for creases (a 0.94 m boulder on
   the fragment pile lost 36 % of its points so and was found as two faces; on a
   noisy block in ``test_tof_boundary_noise.py`` the rule takes 51 % of the top face,
   the margin none, and both the whole crease at its foot);
4. the central Euclidean cluster (the one holding the seed, or the largest) with at
   least ``min_points``;
5. iterative individual scoring (Algorithm 2): each point's cosine between its
   normal and its offset from the object's centroid; the lowest-scoring
   ``removal_fraction`` of the negative points is removed and the centroid
   recomputed, until all are positive;
6. bridge removal (Algorithm 3): points with fewer than 1/``bridge_k`` of the mean
   number of object neighbours are cut (thin strips joining blobs), the largest
   remaining cluster is kept and cut points touching it restored — an opening, so
   blobs keep their edges;
7. beyond the paper, ``concavity_deg``: the candidate is cut at its concave creases
   (local convexity, Stein et al. 2014: neighbours whose normals converge by more
   than 10 deg along the line joining them) into pieces of at least ``min_points``,
   each a candidate of its own — two touching boulders meet in a concave crease even
   where the smoothed small-scale score stays positive across it. The test takes the
   crease normals of ``tof/preprocess`` (0.07 m neighbourhoods; the paper's 0.1 m
   ones blur a crease across it). Pieces under ``min_points`` are dropped even when
   one piece is left (1.4): on a pile of broken rock a candidate runs over creases onto
   the smaller fragments around it, and three 0.25 m fragments came out as one 0.5 m
   "boulder" (fragment-pile set: 36 / 32 / 5 -> 37 / 19 / 4; the heap sets 575 / 77 /
   63 -> 578 / 74 / 60). A candidate the creases cut into pieces that are all under
   ``min_points`` is a cluster of small fragments and is dropped, unless its largest
   piece holds ``whole_share`` (0.8) of it — one object with a few crease points
   (1.4; fragment piles 36 / 24 / 6 -> 36 / 19 / 6 and 84 / 66 / 16 -> 84 / 43 / 16,
   the heap sets unchanged).

The rock around the pile that ``tof/preprocess`` marks ``not_pile`` (a drawpoint's
walls, roof and brow) is flagged from the start at every feature size: no seed there and
no watershed onto it (since 1.6). Before, rough walls above the pile took the first seeds
and up to all ``max_objects`` candidates of a size, and the pile's boulders below them
were never seeded.

``max_objects`` is 40 since 1.7 (the paper's N is 10). Seeds go from the highest point
down, and on a pile whose cobbles lie in one layer on its face those cobbles pass the
1 sigma count as well: ten of them above a boulder used up a feature size's budget, and
the boulder below was never seeded there (the end-on slab of
``tests/test_tof_hard_cases.py``). Forty leaves the project's sets as they were (one
false positive more over six) at 0.19 s more per SR4030 frame (0.83 -> 1.02 s).

Candidates go to ``tof/classify``: ``cand_size`` (m), ``cand_points`` (coarse indices).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from rockcat import state_attrs
from rockcat.plugin import Stage
from rockcat.plugins.tof.neighbours import (components, concave_pairs, graph_components, graph_watershed,
                                            oversize_score, pairs_within)


@dataclass(frozen=True)
class SegmentParams:
    """Segmentation parameters (McKinnon & Marshall defaults but ``max_objects``)."""

    max_objects: int = field(default=40, metadata={"help": "candidates per feature size (the paper: 10)"})
    jump_voxels: float = field(default=2.5, metadata={"help": "watershed / cluster link distance (x coarse voxel)"})
    max_rise: float = field(default=0.10, metadata={"help": "watershed: largest allowed rise (fraction of |score|)"})
    boundary_size_m: float = field(default=0.1, metadata={"help": "small scale for boundary removal (m)"})
    boundary_sigma: float = field(default=0.3, metadata={"help": "boundary removal: score below -this x the pile's small-scale std (0: the paper's < 0)"})
    min_points: int = field(default=30, metadata={"help": "smallest candidate (coarse points)"})
    removal_fraction: float = field(default=0.1, metadata={"help": "Algorithm 2: share of negative points removed per pass"})
    bridge_k: float = field(default=1.5, metadata={"help": "Algorithm 3: bridge when neighbours < mean / k"})
    count_sigma: float = field(default=1.0, metadata={"help": "a candidate counts toward N above this x pile std"})
    max_seeds: int = field(default=2000, metadata={"help": "seeds tried per feature size at most"})
    release_beyond_creases: bool = field(default=True, metadata={"help": "unflag watershed points beyond the creases around the candidate, and those steps 5-7 cut off"})
    concavity_deg: float = field(default=10.0, metadata={"help": "split candidates at creases concave by more than this (deg; 0 off)"})
    whole_share: float = field(default=0.8, metadata={"help": "creases cut a candidate into pieces all under min_points: kept whole when the largest holds this share, else dropped"})


def watershed(seed: int, score: np.ndarray, indptr: np.ndarray, indices: np.ndarray, blocked: np.ndarray,
              max_rise: float) -> np.ndarray:
    """Return the points reached from ``seed`` by steps whose score rises by at most
    ``max_rise`` x |score| of the point stepped from (compiled breadth-first search over
    the CSR neighbour graph ``indptr``, ``indices``)."""
    return graph_watershed(int(seed), np.asarray(score, np.float64), indptr, indices, np.asarray(blocked, bool),
                           float(max_rise))


def central_cluster(pts: np.ndarray, subset: np.ndarray, link: float, seed: int | None,
                    graph: sparse.csr_matrix | None = None) -> np.ndarray:
    """Return the Euclidean cluster of ``subset`` holding ``seed`` (else the largest).
    ``graph``: the neighbour graph of all ``pts`` within ``link``, when the caller has it
    (the same clusters, without a k-d tree per call)."""
    if subset.size == 0:
        return subset
    if graph is None:
        lab = components(pts, link, subset)
    else:
        lab = graph_components(graph.indptr, graph.indices, np.asarray(subset, np.int64))
    if seed is not None and seed in subset:
        keep = lab == lab[np.flatnonzero(subset == seed)[0]]
    else:
        keep = lab == np.bincount(lab).argmax()
    return subset[keep]


def individual_scoring(pts: np.ndarray, nrm: np.ndarray, obj: np.ndarray, fraction: float, min_points: int) -> np.ndarray:
    """Algorithm 2: drop the lowest-scoring negative points until all score positive."""
    obj = obj.copy()
    while len(obj) >= min_points:
        c = pts[obj].mean(axis=0)
        off = pts[obj] - c
        s = np.einsum("ij,ij->i", nrm[obj], off) / np.maximum(np.linalg.norm(off, axis=1), 1e-9)
        neg = np.flatnonzero(s < 0)
        if neg.size == 0:
            break
        k = max(1, int(np.ceil(fraction * neg.size)))
        worst = neg[np.argsort(s[neg])[:k]]
        obj = np.delete(obj, worst)
    return obj


def remove_bridges(pts: np.ndarray, obj: np.ndarray, link: float, k: float,
                   graph: sparse.csr_matrix | None = None) -> np.ndarray:
    """Algorithm 3 as a morphological opening: points with fewer than mean/k object
    neighbours within ``link`` are cut, the largest remaining cluster kept, and cut
    points next to it restored (one dilation), so a thin strip joining two blobs
    separates them while the blobs keep their edges."""
    if len(obj) < 3:
        return obj
    tree = cKDTree(pts[obj])
    counts = tree.query_ball_point(pts[obj], link, return_length=True)
    strong = counts >= counts.mean() / k
    core = central_cluster(pts, obj[strong], link, None, graph)
    if core.size == 0:
        return core
    cut = obj[~strong]
    if cut.size:
        near, _ = _nearest_within(pts[core], pts[cut], link)
        core = np.concatenate([core, cut[near]])
    return np.sort(core)


def _nearest_within(targets: np.ndarray, queries: np.ndarray, link: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (whether each query point has a target point within ``link``, the index
    of its nearest target point — valid where it has)."""
    d, idx = cKDTree(targets).query(queries, distance_upper_bound=link)
    return np.isfinite(d), idx


def split_concave(pts: np.ndarray, nrm: np.ndarray, obj: np.ndarray, link: float, concavity_deg: float,
                  min_points: int, graph: sparse.csr_matrix | None = None, whole_share: float = 0.8) -> list[np.ndarray]:
    """Return ``obj`` cut at its concave creases, as pieces of at least ``min_points``.

    Points meeting a neighbour (within ``link``) concavely (``concave_pairs``: the local
    convexity criterion of Stein et al., CVPR 2014, at ``concavity_deg``) are removed,
    the rest split into Euclidean components, and each removed point within ``link``
    of a piece rejoins the piece nearest to it. Components under
    ``min_points`` are dropped, also when only one piece is left (since 1.4): they are
    smaller fragments beyond a crease the candidate ran over. Largest piece first.
    When no component reaches ``min_points``: ``[obj]`` if the largest holds
    ``whole_share`` of the points off the creases (one object, a few crease points on
    it), else ``[]`` (a cluster of small fragments). ``graph``: the neighbour graph of
    all ``pts`` within ``link``, when the caller has it."""
    if concavity_deg <= 0 or len(obj) < 2 * min_points:
        return [obj]
    P, N = pts[obj], nrm[obj]
    if graph is None:
        i, j = pairs_within(P, link)
    else:
        sub = graph[obj][:, obj].tocoo()
        i, j = sub.row.astype(np.int64), sub.col.astype(np.int64)
    crease = np.zeros(len(obj), bool)
    crease[i[concave_pairs(P, N, i, j, concavity_deg)]] = True
    inner = np.flatnonzero(~crease)
    if inner.size == 0:
        return [obj]
    flat = ~crease[i] & ~crease[j]
    links = sparse.coo_matrix((np.ones(int(flat.sum()), bool), (i[flat], j[flat])), shape=(len(obj), len(obj)))
    _, lab = np.unique(connected_components(links, directed=False)[1][inner], return_inverse=True)
    sizes = np.bincount(lab)
    big = np.flatnonzero(sizes >= min_points)
    if big.size == 0:  # one object with a few crease points, or a cluster of small fragments
        return [obj] if sizes.max() >= whole_share * inner.size else []
    piece = -np.ones(len(obj), np.int64)
    keep = np.isin(lab, big)
    piece[inner[keep]] = lab[keep]
    rest = np.flatnonzero(piece < 0)
    if rest.size:
        ok, near = _nearest_within(P[piece >= 0], P[rest], link)
        piece[rest[ok]] = piece[piece >= 0][near[ok]]
    return [np.sort(obj[piece == b]) for b in big[np.argsort(-sizes[big])]]


def boundary_points(small_scale: np.ndarray, sigma: float) -> np.ndarray:
    """Return the points boundary removal takes out: a small-scale score under
    -``sigma`` x the pile's small-scale deviation (the paper: under 0). A flat face
    scores 0 plus the range noise's share, about as often under 0 as over it."""
    return small_scale < -sigma * small_scale.std()


def _beyond(pts: np.ndarray, region: np.ndarray, obj: np.ndarray, convex: np.ndarray, link: float) -> np.ndarray:
    """Return the points of a watershed ``region`` beyond the creases around its
    central cluster ``obj``: ``convex`` points (not boundary points) not in it and not
    within ``link`` of it — another object's surface the watershed ran onto."""
    rest = region[convex[region] & ~np.isin(region, obj)]
    if rest.size == 0 or obj.size == 0:
        return rest
    near, _ = _nearest_within(pts[obj], pts[rest], link)
    return rest[~near]


def run(state: xr.Dataset, p: SegmentParams) -> xr.Dataset:
    pts = state["cxyz"].values.astype(np.float64)
    nrm = state["cnormal"].values.astype(np.float64)
    crease_nrm = state["ccrease_normal"].values.astype(np.float64) if "ccrease_normal" in state else nrm
    up = state_attrs.up(state)
    link = p.jump_voxels * float(state.attrs.get("coarse_voxel_m", 0.03))
    n = len(pts)
    tree = cKDTree(pts)
    i, j = pairs_within(pts, link, tree)
    graph = sparse.csr_matrix((np.ones(len(i), bool), (i, j)), shape=(n, n))
    small_scale = oversize_score(pts, nrm, p.boundary_size_m)
    convex = ~boundary_points(small_scale, p.boundary_sigma)  # step 3
    height = pts @ up
    not_pile = state["not_pile"].values.astype(bool) if "not_pile" in state else np.zeros(n, bool)
    sizes, members, seeds = [], [], []
    for si, r in enumerate(state["size"].values):
        score = state["score"].values[si].astype(np.float64)
        sigma = float(state["pile_score_std"].values[si])
        flagged = not_pile.copy()  # no seed on the rock around the pile, no watershed onto it
        order = np.argsort(-height, kind="stable")
        found = tries = 0
        for seed in order:
            if found >= p.max_objects or tries >= p.max_seeds:
                break
            if flagged[seed]:
                continue
            if score[seed] <= 0:
                flagged[seed] = True
                continue
            tries += 1
            seed = int(seed)
            region = watershed(seed, score, graph.indptr, graph.indices, flagged, p.max_rise)
            flagged[region] = True
            obj = central_cluster(pts, region[convex[region]], link, seed, graph)
            kept, pieces = obj, []  # a candidate dropped by steps 5-6 keeps its central cluster
            if len(obj) >= p.min_points:
                obj = individual_scoring(pts, nrm, obj, p.removal_fraction, p.min_points)
                obj = remove_bridges(pts, obj, link, p.bridge_k, graph)
                if len(obj) >= p.min_points:
                    pieces = split_concave(pts, crease_nrm, obj, link, p.concavity_deg, p.min_points, graph,
                                           p.whole_share)
                    kept = np.concatenate(pieces) if pieces else obj[:0]
            if p.release_beyond_creases:  # the convex points beyond what is kept: a neighbour's surface
                flagged[_beyond(pts, region, kept, convex, link)] = False
                flagged[seed] = True
            for piece in pieces:
                sizes.append(float(r))
                members.append(piece.astype(np.int32))
                seeds.append(seed)
                found += int(score[piece].mean() > p.count_sigma * sigma)
    cand = np.empty(len(members), dtype=object)
    cand[:] = members
    return state.assign(
        cand_size=(("cand",), np.asarray(sizes, float), {"units": "m"}),
        cand_points=(("cand",), cand),
        cand_seed=(("cand",), np.asarray(seeds, np.int64)),
    )


STAGE = Stage(name="mm-segment", slot="tof/segment", version="1.7", params=SegmentParams, run=run,
              doc="seeded watershed, boundary removal, central cluster, Algorithms 2 and 3, per feature size",
              requires=("cxyz", "cnormal", "score", "pile_score_std", "attrs.up"),
              uses=("ccrease_normal", "not_pile", "attrs.coarse_voxel_m"),
              provides=("cand_points", "cand_seed", "cand_size"))
