"""tof/segment's boundary removal: range noise on a flat face is not a crease."""

import numpy as np

from rockcat.plugins.tof.neighbours import oversize_score
from rockcat.plugins.tof.segment import boundary_points


def _box_on_ground(noise_m: float = 0.01, step: float = 0.03, seed: int = 0):
    """A 0.8 m square block, 0.3 m high, on level ground, seen from above: 3 cm samples
    with ``noise_m`` of range noise along z; returns points, normals (the true ones, as a
    0.1 m PCA gives on a face) and masks of the block's top face and of the ground
    within 6 cm of the block's foot (the concave crease)."""
    rng = np.random.default_rng(seed)
    g = np.arange(-1.0, 1.0, step)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    inside = (np.abs(x) < 0.4) & (np.abs(y) < 0.4)
    top = np.column_stack([x[inside], y[inside], np.full(inside.sum(), 0.3)])
    ground = np.column_stack([x[~inside], y[~inside], np.zeros((~inside).sum())])
    side_t = np.arange(-0.4, 0.4, step)
    side_z = np.arange(step, 0.3, step)
    t, z = (a.ravel() for a in np.meshgrid(side_t, side_z))
    sides, side_n = [], []
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        p = np.zeros((len(t), 3))
        p[:, axis], p[:, 1 - axis], p[:, 2] = sign * 0.4, t, z
        n = np.zeros(3)
        n[axis] = sign
        sides.append(p)
        side_n.append(np.tile(n, (len(t), 1)))
    pts = np.vstack([top, ground, *sides])
    nrm = np.vstack([np.tile([0, 0, 1.0], (len(top) + len(ground), 1)), *side_n])
    pts[:, 2] += rng.normal(0, noise_m, len(pts))
    is_top = np.zeros(len(pts), bool)
    is_top[: len(top)] = True
    gx, gy = pts[len(top):len(top) + len(ground), 0], pts[len(top):len(top) + len(ground), 1]
    foot = np.zeros(len(pts), bool)
    foot[len(top):len(top) + len(ground)] = np.maximum(np.abs(gx), np.abs(gy)) < 0.46
    return pts, nrm, is_top, foot


def test_the_paper_rule_takes_noise_on_a_face_for_creases():
    pts, nrm, top, _ = _box_on_ground()
    small = oversize_score(pts, nrm, 0.1)
    interior = top & (np.abs(pts[:, 0]) < 0.3) & (np.abs(pts[:, 1]) < 0.3)
    assert boundary_points(small, 0.0)[interior].mean() > 0.3  # under 0: a third of the face or more


def test_a_margin_keeps_the_face_and_still_finds_the_crease():
    pts, nrm, top, foot = _box_on_ground()
    small = oversize_score(pts, nrm, 0.1)
    interior = top & (np.abs(pts[:, 0]) < 0.3) & (np.abs(pts[:, 1]) < 0.3)
    cut = boundary_points(small, 0.3)
    assert cut[interior].mean() < 0.15
    assert cut[foot].mean() > 0.8
