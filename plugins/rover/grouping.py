"""Image-only rock grouping: soil by texture-like boundaries, rocks as joined pieces.

Without XYZ the paper's rules call nearly every non-background segment a rock,
because mean shift cuts smooth albedo ramps and texture of the soil into many
regions. The physical difference is at the boundaries: soil regions meet where
brightness varies no faster than the soil's own texture, whereas a rock's outline
is an occluding contour, a step edge.

Boundary strength between two adjacent regions is the mean Gaussian gradient
magnitude (sigma 1 px, 8-bit grey levels per pixel) over the pixel pairs that
cross their shared boundary. Its *step* is that strength divided by the interior
gradient (texture) of the less textured of the two regions — scale-free, so it
holds for smooth synthetic soil and for pebbly real soil alike. Then:

1. **Soil**: regions joined through boundaries with a step under ``soil_edge``
   and with textures within a factor ``texture_ratio`` of each other (sky and
   dark, uniform regions excluded) form components; the largest (by area) is the
   soil. The texture test stops the soil from running up the smooth shading of a
   rounded rock whose rim happens to match the soil's brightness. The paper's largest region is not trusted alone: in low sun
   the largest region can be shadow.
2. **Pieces of one rock** (lit face, shaded face, texture) are joined when the
   boundary strength between them is under ``join_ratio`` x the stronger of their
   two outlines' mean strength elsewhere — a rock piece meets the soil with a step edge and its sibling piece
   with a much weaker one, whereas two touching rocks (or a rock and a patch of
   soil cut off between rocks) meet along an edge as strong as their outlines.
3. A component sharing at least ``enclose_fraction`` of its outline with one
   larger component lies inside it (a texture spot on a rock face) and joins it.
   Steps 2 and 3 run ``join_passes`` times on the component graph.
4. Dark, uniform regions (the paper's shadow rule without its size limit) join
   the rock component they share the most boundary with — the shaded face of a
   rock; a dark region touching no rock piece stays out (a shadow on soil).
5. Rocks are compact bodies: a component whose footprint has a solidity (area /
   convex-hull area) under ``min_solidity`` is soil or a chain of several objects
   and is dropped — unless its part without dark regions is compact: then the
   dark part was a cast shadow, not a shaded face, and only the lit part is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from rockcat.plugins.rover.regions import relabel_sequential, solidity


def boundary_strength(seg: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return (a, b, strength, length) for every adjacent region pair a < b (4-neighbourhood):
    the mean of ``g`` over the two pixels of each boundary crossing, and the crossing count (px)."""
    n = int(seg.max()) + 1
    keys, vals = [], []
    for s1, s2, g1, g2 in ((seg[:, :-1], seg[:, 1:], g[:, :-1], g[:, 1:]), (seg[:-1], seg[1:], g[:-1], g[1:])):
        m = s1 != s2
        lo = np.minimum(s1[m], s2[m]).astype(np.int64)
        hi = np.maximum(s1[m], s2[m]).astype(np.int64)
        keys.append(lo * n + hi)
        vals.append(0.5 * (g1[m] + g2[m]))
    k = np.concatenate(keys)
    if k.size == 0:
        e = np.empty(0, np.int64)
        return e, e, np.empty(0), np.empty(0)
    u, inv = np.unique(k, return_inverse=True)
    length = np.bincount(inv).astype(np.float64)
    strength = np.bincount(inv, weights=np.concatenate(vals)) / length
    return u // n, u % n, strength, length


def interior_gradient(seg: np.ndarray, g: np.ndarray, n: int) -> np.ndarray:
    """Return per region the mean of ``g`` over its interior pixels (3 x 3 neighbourhood in
    the region; all its pixels when it has no interior), in the units of ``g``."""
    interior = ndi.maximum_filter(seg, 3) == ndi.minimum_filter(seg, 3)
    cnt_i = np.bincount(seg[interior], minlength=n)
    mean_i = np.bincount(seg[interior], weights=g[interior], minlength=n) / np.maximum(cnt_i, 1)
    mean_all = np.bincount(seg.ravel(), weights=g.ravel(), minlength=n) / np.maximum(np.bincount(seg.ravel(), minlength=n), 1)
    return np.where(cnt_i > 0, mean_i, mean_all)


def _components(n: int, a: np.ndarray, b: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Return the component label of each of ``n`` nodes joined by the ``active`` edges."""
    graph = coo_matrix((np.ones(int(active.sum())), (a[active], b[active])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _component_pairs(root: np.ndarray, a, b, s, c, pair_ok: np.ndarray, n: int):
    """Return per-component outline length (px) and strength sum over all its outer
    boundaries, and the component pairs allowed by ``pair_ok`` (per region pair) with
    their shared length and strength sum."""
    ra, rb = root[a], root[b]
    cross = ra != rb
    ends = np.r_[ra[cross], rb[cross]]
    length = np.bincount(ends, weights=np.r_[c[cross], c[cross]], minlength=n)
    ssum = np.bincount(ends, weights=np.r_[(s * c)[cross], (s * c)[cross]], minlength=n)
    m = cross & pair_ok
    lo = np.minimum(ra[m], rb[m])
    hi = np.maximum(ra[m], rb[m])
    u, inv = np.unique(lo * n + hi, return_inverse=True)
    shared = np.bincount(inv, weights=c[m])
    shared_s = np.bincount(inv, weights=(s * c)[m])
    return length, ssum, u // n, u % n, shared, shared_s


@dataclass(frozen=True)
class SoilSplit:
    """Regions of one image split into soil and the rest, with their boundary graph."""

    seg: np.ndarray  # int64 region labels 0..n-1
    a: np.ndarray  # adjacent region pairs a < b
    b: np.ndarray
    strength: np.ndarray  # boundary strength per pair (grey levels / px)
    step: np.ndarray  # boundary step per pair (dimensionless)
    length: np.ndarray  # boundary length per pair (px)
    count: np.ndarray  # pixels per region
    plain: np.ndarray  # per region: neither excluded nor dark
    root: np.ndarray  # per region: component after the soil flood
    soil: np.ndarray  # per region: part of the soil component


def find_soil(
    g: np.ndarray,
    seg: np.ndarray,
    background: int,
    excluded: np.ndarray,
    dark: np.ndarray,
    soil_edge: float,
    texture_ratio: float,
) -> SoilSplit:
    """Return the soil split of an image (rule 1 of the module docstring).

    ``g`` is the image gradient (``regions.image_gradient``), ``seg`` the segment labels
    0..n-1, ``background`` the paper's background region, ``excluded`` (per region)
    sky and invalid regions, ``dark`` (per region) the dark, uniform regions.
    """
    seg = seg.astype(np.int64)
    n = int(seg.max()) + 1
    a, b, s, c = boundary_strength(seg, g)
    cnt = np.bincount(seg.ravel(), minlength=n).astype(np.float64)
    plain = ~excluded & ~dark
    texture = interior_gradient(seg, g, n)
    floor = 0.5 * float(np.median(g[seg == background]))
    smooth_side = np.maximum(np.minimum(texture[a], texture[b]), max(floor, 0.1))
    step = s / smooth_side
    same_texture = np.maximum(texture[a], texture[b]) < texture_ratio * smooth_side
    root = _components(n, a, b, (step < soil_edge) & same_texture & plain[a] & plain[b])
    area = np.bincount(root, weights=np.where(plain, cnt, 0.0), minlength=n)
    soil = plain & (root == np.argmax(area))
    return SoilSplit(seg, a, b, s, step, c, cnt, plain, root, soil)


def group_rocks(
    split: SoilSplit,
    dark: np.ndarray,
    join_ratio: float,
    enclose_fraction: float,
    join_passes: int,
    min_solidity: float,
) -> np.ndarray:
    """Return int32 rock-candidate labels (1..k, 0 elsewhere) for an image without XYZ
    (rules 2-5 of the module docstring); ``dark`` per region as for :func:`find_soil`."""
    seg, a, b, s, c, cnt, plain, root = (split.seg, split.a, split.b, split.strength, split.length,
                                         split.count, split.plain, split.root)
    n = cnt.size
    rockish = plain & ~split.soil
    # 2.-3. join pieces of one rock on the component graph
    both = rockish[a] & rockish[b]
    for _ in range(join_passes):
        length, ssum, p, q, shared, shared_s = _component_pairs(root, a, b, s, c, both, n)
        if p.size == 0:
            break
        edge = shared_s / shared
        out_p = (ssum[p] - shared_s) / np.maximum(length[p] - shared, 1.0)
        out_q = (ssum[q] - shared_s) / np.maximum(length[q] - shared, 1.0)
        join = edge < join_ratio * np.maximum(out_p, out_q)
        comp_area = np.bincount(root, weights=cnt, minlength=n)
        small = np.where(comp_area[p] <= comp_area[q], p, q)
        join |= shared >= enclose_fraction * length[small]
        if not join.any():
            break
        merged = _components(n, np.r_[p[join], np.arange(n)], np.r_[q[join], np.arange(n)],
                             np.ones(int(join.sum()) + n, bool))
        root = merged[root]
    # 4. dark regions join the rock component they share the most boundary with
    lab = np.where(rockish, root + 1, 0)
    d_is_a = dark[a] & rockish[b]
    d_is_b = dark[b] & rockish[a]
    d = np.r_[a[d_is_a], b[d_is_b]]
    comp = np.r_[root[b[d_is_a]], root[a[d_is_b]]]
    w = np.r_[c[d_is_a], c[d_is_b]]
    if d.size:
        u, inv = np.unique(d * n + comp, return_inverse=True)
        tot = np.bincount(inv, weights=w)
        dd, cmp_ = u // n, u % n
        order = np.lexsort((-tot, dd))  # per dark region, the largest shared boundary first
        first = np.r_[True, dd[order][1:] != dd[order][:-1]]
        lab[dd[order][first]] = cmp_[order][first] + 1
    # 5. rocks are compact: drop components whose footprint is far from convex
    out = relabel_sequential(lab[seg].astype(np.int32))
    k = int(out.max())
    keep = solidity(out) >= min_solidity
    keep[0] = False
    # a component that is compact only without its dark part keeps the lit part alone
    lit = np.where(plain[seg], out, 0)
    keep_lit = np.zeros(k + 1, bool)
    lit_solid = solidity(lit)
    keep_lit[:lit_solid.size] = lit_solid >= min_solidity
    keep_lit &= ~keep
    keep_lit[0] = False
    out = np.where(keep[out] | (keep_lit[out] & plain[seg]), out, 0)
    return relabel_sequential(out.astype(np.int32))
