"""The rock around a pile: walls, roof and brow, found before the boulders.

A capture of a drawpoint or a muck bay shows more than the pile: the drawpoint's side
walls, its roof, the drive's wall around the opening with the brow above it. They are
blasted rock, rough at the scale of a boulder, so the oversize score finds "boulders"
on them. What tells them from the pile is physics, not texture: broken rock comes to
rest at its angle of repose (35-40 degrees), so no part of a pile's surface larger than
a boulder is steeper than about 60 degrees from up, while walls are vertical and a roof
faces down; and at the scale of metres they are planes.

``rock_around`` finds them in four steps. (1) Normals at the scale of a boulder
(``normal_radius_m``, 0.3 m: PCA over the coarse points, Open3D), which average out the
cobbles that make a pile's 0.1 m normals point anywhere. (2) Steep points: normals more
than ``steep_deg`` from up (vertical, or facing down). (3) Their connected pieces:
points within ``link_m`` whose normals agree within ``bend_deg`` (so that a roof and the
brow face below it, meeting at an edge, are two pieces). (4) Planes in each piece
(RANSAC: a piece may bend round a corner, a wall into the roof):
a plane is rock around the pile when it is larger than
any boulder's face — at least ``min_points`` points spanning ``min_extent_m`` along its
main direction and ``min_width_m`` across — and flat at that scale (its points within
``max_thickness_m`` of its plane, the roughness of blasted rock): a boulder's steep flank
is smaller and curved, and the pile between boulders is not steep. A piece is a ``roof``
when it faces down (its plane's normal more than 60 degrees below the horizontal), a
``face`` when it faces the sensor (a brow, the wall around an opening, a bench face:
within 45 degrees of the line of sight), else a ``wall``. The pile's floor is level and
never found (it is no trouble either: level ground scores no oversize).

``tof/preprocess`` runs the search (:func:`pile_mask`) on the coarse points, before any
score: the pile's score deviation leaves that rock out (``tof/score``), no watershed
seeds on it or runs onto it (``tof/segment``), and no boulder grows over it
(``tof/shape``). Searched only after the candidates, as until ``mm-classify`` 1.14, the
walls took the segmentation's candidates per feature size (up to 10 of 10 on a
drawpoint frame), and the pile's boulders were never seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rockcat.plugins.tof.neighbours import components, pairs_within
from rockcat.plugins.tof.open3d_threads import open3d


@dataclass(frozen=True)
class WallParams:
    """Settings of the search for the rock around the pile (ours)."""

    normal_radius_m: float = 0.3  # normals at a boulder's scale (m)
    steep_deg: float = 60.0  # steeper than this from up is not pile surface (repose 35-40 deg)
    link_m: float = 0.08  # steep points this close are one piece (m; under 3 coarse voxels) ...
    bend_deg: float = 30.0  # ... when their normals agree within this
    min_points: int = 400  # coarse points a piece needs (about 0.4 m^2 at 3 cm)
    min_extent_m: float = 1.5  # its span along its main direction (larger than a boulder) ...
    min_width_m: float = 0.2  # ... and across it (m; a brow at the top of the frame is a strip)
    max_thickness_m: float = 0.6  # flat at that scale: its points' spread off its plane (m, 5-95 %)
    grow_steep_deg: float = 60.0  # a plane found grows over the points of its slab steeper than this from up
                                  # (a pile's face at rest: 35-40 deg)


MAX_ROCK_AROUND_FRAME = 0.7  # the rock around a pile takes at most this share of a frame (drawpoints: 0.3-0.45)


def pile_mask(points: np.ndarray, up: np.ndarray, grazing_step: float = 0.0) -> tuple[np.ndarray, str | None]:
    """Return which coarse ``points`` (n, 3, sensor frame, m) are the rock around the pile
    (bool, n; :func:`rock_around`, ``grazing_step`` as there) and the scene note saying
    what was found, or None when nothing was. A search that would take more than
    ``MAX_ROCK_AROUND_FRAME`` of the frame is declined (the pile itself looks like a wall:
    its up is wrong, or there is no pile) and says so."""
    around, pieces = rock_around(points, up, grazing_step=grazing_step)
    if len(around) and around.mean() > MAX_ROCK_AROUND_FRAME:
        return np.zeros(len(points), bool), (
            f"pile: the rock-around search would take {around.mean():.0%} of the frame as walls or roof; "
            f"not applied (is the frame's up right?)")
    if not pieces:
        return around, None
    kinds = ", ".join(f"{k} {c} points" for k, c in pieces)
    return around, (f"pile: {int(around.sum())} of {len(points)} coarse points lie on the rock around it "
                    f"({kinds}; steep and flat at a boulder's scale): no seed, candidate or boulder there")


def rock_around(points: np.ndarray, up: np.ndarray, p: WallParams = WallParams(), grazing_step: float = 0.0
                ) -> tuple[np.ndarray, list[tuple[str, int]]]:
    """Return, for coarse ``points`` (n, 3, sensor frame, m; the sensor at the origin)
    and the pile's ``up``, which points lie on the rock around the pile (bool, n) and the
    pieces found as (kind, points) with kind ``wall``, ``roof`` or ``face``.

    ``grazing_step``: the spacing of neighbouring returns on a surface seen at the
    steepest incidence the frame keeps, per metre of range (pixel pitch / cos(incidence);
    0 for an unorganized frame). Steep points are linked within ``link_m`` or within that
    spacing at their range, whichever is wider: a side wall seen along its length from
    6 m by an SR4030 has its returns 8 cm apart, more than ``link_m``, and fell apart
    into pieces too small to be taken."""
    o3d = open3d()
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(points)
    out = np.zeros(n, bool)
    found: list[tuple[str, int]] = []
    if n < p.min_points:
        return out, found
    u = np.asarray(up, float) / np.linalg.norm(up)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(p.normal_radius_m, 80))
    pc.orient_normals_towards_camera_location(np.zeros(3))
    normals = np.asarray(pc.normals)
    steep = np.flatnonzero(normals @ u < np.cos(np.radians(p.steep_deg)))
    if steep.size < p.min_points:
        return out, found
    link = _link(points, p.link_m, grazing_step)
    pairs = np.column_stack(pairs_within(points[steep], link[steep]))
    ns = normals[steep]
    pairs = pairs[np.einsum("ij,ij->i", ns[pairs[:, 0]], ns[pairs[:, 1]]) >= np.cos(np.radians(p.bend_deg))]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(steep.size, steep.size))
    _, label = connected_components(graph, directed=False)
    rng = np.random.default_rng(0)
    for k in np.flatnonzero(np.bincount(label) >= p.min_points):
        rest = steep[label == k]
        for _ in range(MAX_PLANES):  # a piece may bend round a corner (wall into roof): one plane at a time
            if rest.size < p.min_points:
                break
            members = _plane(points[rest], normals[rest], p, rng)
            if members is None:
                break
            piece, rest = rest[members], rest[~members]
            plane = _kind(points[piece], u, p)
            if plane:
                kind, centre, normal = plane
                grown = _grow(points, normals, u, piece, centre, normal, p, link)
                found.append((kind, int((~out[grown]).sum())))
                out[grown] = True
    return out, found


def _link(points: np.ndarray, link_m: float, grazing_step: float) -> np.ndarray:
    """Return each point's linking distance (m): ``link_m``, or the spacing of returns on a
    surface seen at a grazing angle at its range (``grazing_step`` x range) when wider."""
    return np.maximum(link_m, grazing_step * np.linalg.norm(points, axis=1))


def _grow(points: np.ndarray, normals: np.ndarray, up: np.ndarray, piece: np.ndarray, centre: np.ndarray,
          normal: np.ndarray, p: WallParams, link: np.ndarray) -> np.ndarray:
    """Return ``piece`` (indices of a plane found as rock around the pile, through
    ``centre`` with unit ``normal``) grown over the points connected to it (within
    their ``link`` distances, m) that lie in its slab (within half of ``max_thickness_m`` of its plane) and
    are steeper than a pile's face can be at rest (normals more than ``grow_steep_deg``
    from up): the bumps of blasted rock tilt the boulder-scale normals of a wall by up to
    40 degrees, and strips of it were left between the pieces found, where the oversize
    score seeded "boulders"."""
    near = np.abs((points - centre) @ normal) <= p.max_thickness_m / 2
    near &= normals @ up < np.cos(np.radians(p.grow_steep_deg))
    near[piece] = True
    idx = np.flatnonzero(near)
    label = components(points, link, idx)
    return idx[np.isin(label, np.unique(label[np.isin(idx, piece)]))]


MAX_PLANES = 8  # planes taken from one connected piece at most (a drawpoint's opening holds 5 or more)
TRIALS = 60  # RANSAC proposals per plane


def _plane(pts: np.ndarray, nrm: np.ndarray, p: WallParams, rng) -> np.ndarray | None:
    """Return the points (bool) of the best plane through ``pts``: within half of
    ``max_thickness_m`` of it and facing its way (normals within 40 degrees); None when
    no proposal is a plane."""
    facing = np.cos(np.radians(40.0))
    best, best_n = None, 0
    for _ in range(TRIALS):
        a, b, c = pts[rng.integers(0, len(pts), 3)]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-6:
            continue
        n /= np.linalg.norm(n)
        if n @ -a < 0:
            n = -n
        on = (np.abs((pts - a) @ n) <= p.max_thickness_m / 2) & (nrm @ n >= facing)
        if on.sum() > best_n:
            best, best_n = on, int(on.sum())
    return best


def _kind(pts: np.ndarray, up: np.ndarray, p: WallParams) -> tuple[str, np.ndarray, np.ndarray] | None:
    """Return what a plane's points ``pts`` are (``wall``, ``roof``, ``face``) with the
    plane measured (its centre and its unit normal, toward the sensor), or None when they
    are too few, too small or too thick to be the rock around a pile."""
    if len(pts) < p.min_points:
        return None
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    span = np.percentile((pts - centre) @ vt.T, 95, axis=0) - np.percentile((pts - centre) @ vt.T, 5, axis=0)
    if span[0] < p.min_extent_m or span[1] < p.min_width_m or span[2] > p.max_thickness_m:
        return None
    normal = vt[2] * (1 if vt[2] @ -centre >= 0 else -1)
    if normal @ up >= np.cos(np.radians(p.steep_deg)):
        return None  # the plane of the piece is pile-like
    sight = centre / np.linalg.norm(centre)
    kind = ("roof" if normal @ up < -np.sin(np.radians(60))
            else "face" if normal @ -sight > np.cos(np.radians(45)) else "wall")
    return kind, centre, normal
