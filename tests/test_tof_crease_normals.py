"""The concave split of tof/segment uses normals from a smaller neighbourhood than the
paper's 0.1 m: a 20-degree crease between two faces, blurred by the paper's normals,
still cuts the candidate in two."""

import numpy as np

from rockcat.plugins.tof.neighbours import voxel_grid
from rockcat.plugins.tof.preprocess import PreprocessParams, normals_toward
from rockcat.plugins.tof.segment import SegmentParams, split_concave


def _valley(crease_deg: float, noise_m: float = 0.003):
    """Two planar faces meeting in a concave crease of ``crease_deg`` (the angle between
    their normals) 4 m in front of the sensor, sampled every 1.2 cm with range noise."""
    rng = np.random.default_rng(0)
    g = np.arange(-0.3, 0.3, 0.012)
    x, y = np.meshgrid(g, g)
    z = np.tan(np.radians(crease_deg / 2)) * np.abs(x)
    return np.column_stack([x.ravel(), y.ravel(), 4.0 - z.ravel()]) + rng.normal(0, noise_m, (x.size, 3))


def _pieces(pts: np.ndarray, radius: float) -> tuple[np.ndarray, list[np.ndarray]]:
    """Return the coarse points and the pieces the concave split cuts them into."""
    p, s = PreprocessParams(), SegmentParams()
    nrm = normals_toward(pts, radius, np.zeros(3))
    c, _, (cn,) = voxel_grid(pts, p.coarse_voxel_m, nrm)
    cn /= np.linalg.norm(cn, axis=1, keepdims=True)
    return c, split_concave(c, cn, np.arange(len(c)), s.jump_voxels * p.coarse_voxel_m, s.concavity_deg, s.min_points)


def test_a_20_degree_crease_splits_with_crease_normals_only():
    pts = _valley(20)
    p = PreprocessParams()
    assert len(_pieces(pts, p.normal_radius_m)[1]) == 1  # the paper's 0.1 m normals blur it
    c, pieces = _pieces(pts, p.crease_radius_m)
    assert len(pieces) == 2
    for piece in pieces:  # each piece is one face: its points on one side of the crease
        side = np.sign(c[piece, 0])
        assert max((side > 0).mean(), (side < 0).mean()) > 0.9


def test_a_plane_stays_whole_with_crease_normals():
    assert len(_pieces(_valley(0), PreprocessParams().crease_radius_m)[1]) == 1
