"""Boulder dimensions from one viewpoint: the hidden back completed by mirroring."""

import numpy as np

from rockcat.plugins.tof.shape import completed, principal_dims


def _front_of_ellipsoid(axes=(0.4, 0.3, 0.2), at=(0.3, -0.2, 4.0), n=20000, seed=0):
    """Points of the half of an ellipsoid (semi-axes ``axes``, m) that a sensor at the
    origin sees: surface points whose outward normal faces the sensor."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    a = np.asarray(axes)
    pts = u * a + np.asarray(at)
    normals = u / a
    return pts[np.einsum("ij,ij->i", normals, -pts) > 0]


def test_mirroring_restores_the_depth_the_sensor_cannot_see():
    front = _front_of_ellipsoid()
    full = [0.8, 0.6, 0.4]  # 2 x the semi-axes
    seen = principal_dims(front)
    done = principal_dims(completed(front))
    assert seen[2] < 0.6 * full[2]  # the visible surface alone: about half as deep
    for got, want in zip(done, full):
        assert abs(got - want) / want < 0.1


def test_mirroring_leaves_the_extent_across_the_view():
    front = _front_of_ellipsoid()
    v = front.mean(axis=0) / np.linalg.norm(front.mean(axis=0))
    across = front - np.outer(front @ v, v)
    both = completed(front)
    across2 = both - np.outer(both @ v, v)
    assert np.allclose(np.ptp(across, axis=0), np.ptp(across2, axis=0))
