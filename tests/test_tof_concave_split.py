"""tof/segment cuts a candidate at concave creases: two touching boulders become two."""

import numpy as np

from rockcat.plugins.tof.segment import split_concave


def _caps(centres: list[tuple[float, float]], radius: float | list[float] = 0.3, step: float = 0.02):
    """The upper surface of spheres of ``radius`` (m, one or one per sphere) at height 0
    seen from above, sampled every ``step`` m; returns points, outward unit normals and
    which sphere each point lies on."""
    radii = np.broadcast_to(np.asarray(radius, float), (len(centres),))
    g = np.arange(-1.0, 1.5, step)
    x, y = np.meshgrid(g, g)
    best = np.full(x.shape, -np.inf)
    which = np.full(x.shape, -1)
    for k, (cx, cy) in enumerate(centres):
        d2 = (x - cx) ** 2 + (y - cy) ** 2
        z = np.where(d2 < radii[k] ** 2, np.sqrt(np.clip(radii[k] ** 2 - d2, 0, None)), -np.inf)
        which = np.where(z > best, k, which)
        best = np.maximum(best, z)
    on = which >= 0
    pts = np.column_stack([x[on], y[on], best[on]])
    c = np.array([(*centres[k], 0.0) for k in which[on]])
    nrm = (pts - c) / radii[which[on]][:, None]
    return pts, nrm, which[on]


def test_two_touching_boulders_split_at_their_crease():
    pts, nrm, which = _caps([(0.0, 0.0), (0.5, 0.0)])
    pieces = split_concave(pts, nrm, np.arange(len(pts)), 0.075, 10.0, 30)
    assert len(pieces) == 2
    for piece in pieces:
        share = np.bincount(which[piece], minlength=2) / len(piece)
        assert share.max() > 0.97  # each piece is one boulder
    assert sum(len(p) for p in pieces) >= 0.97 * len(pts)  # crease points rejoin a piece


def test_one_convex_boulder_stays_whole():
    pts, nrm, _ = _caps([(0.0, 0.0)])
    pieces = split_concave(pts, nrm, np.arange(len(pts)), 0.075, 10.0, 30)
    assert len(pieces) == 1 and len(pieces[0]) >= 0.99 * len(pts)  # at most a stray rim point lost


def test_zero_angle_turns_the_split_off():
    pts, nrm, _ = _caps([(0.0, 0.0), (0.5, 0.0)])
    pieces = split_concave(pts, nrm, np.arange(len(pts)), 0.075, 0.0, 30)
    assert len(pieces) == 1



def test_smaller_fragments_beyond_a_crease_are_cut_off():
    # a 0.6 m boulder with two 0.16 m fragments against it, each under the piece size
    pts, nrm, which = _caps([(0.0, 0.0), (0.36, 0.0), (-0.3, 0.22)], radius=[0.3, 0.08, 0.08])
    assert np.isin(which, [1, 2]).sum() > 0.08 * len(pts)
    pieces = split_concave(pts, nrm, np.arange(len(pts)), 0.075, 10.0, 60)
    assert len(pieces) == 1
    assert np.mean(which[pieces[0]] == 0) > 0.98  # the boulder alone ...
    assert np.sum(which[pieces[0]] == 0) >= 0.97 * np.sum(which == 0)  # ... and all of it


def test_a_cluster_of_small_fragments_is_no_candidate():
    # four 0.16 m fragments side by side, each under the piece size: no boulder among them
    pts, nrm, which = _caps([(0.0, 0.0), (0.15, 0.0), (0.0, 0.15), (0.15, 0.15)], radius=0.08)
    assert all(np.sum(which == k) < 60 for k in range(4)) and len(pts) >= 120
    assert split_concave(pts, nrm, np.arange(len(pts)), 0.075, 10.0, 60) == []
    # one object of the same size with a crease or two on it stays whole
    one, one_nrm, _ = _caps([(0.0, 0.0)], radius=0.2)
    assert len(split_concave(one, one_nrm, np.arange(len(one)), 0.075, 10.0, 300)[0]) >= 0.99 * len(one)
