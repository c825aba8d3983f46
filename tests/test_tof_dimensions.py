"""Boulder dimensions from one viewpoint: the hidden back completed by mirroring."""

import numpy as np

from rockcat.plugins.tof.shape import completed_dims, principal_dims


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
    done = completed_dims(front)
    assert seen[2] < 0.6 * full[2]  # the visible surface alone: about half as deep
    for got, want in zip(done, full):
        assert abs(got - want) / want < 0.1


def test_a_face_receding_along_the_view_is_no_phantom_length():
    # a 0.3 x 0.3 m slab's top, its normal 70 deg off the line of sight (a fragment's
    # top seen at a grazing angle): doubling its 0.28 m of depth made it 0.56 m long
    g = np.linspace(-0.15, 0.15, 60)
    a, b = np.meshgrid(g, g)
    tilt = np.radians(70)
    face = np.column_stack([a.ravel(), b.ravel() * np.cos(tilt), 4.0 + b.ravel() * np.sin(tilt)])
    dims = completed_dims(face)
    assert dims[0] <= 0.31  # the slab's own length
    assert principal_dims(np.vstack([face, face + np.outer(2 * (np.percentile(face[:, 2], 95) - face[:, 2]),
                                                             [0, 0, 1])]))[0] > 0.4  # what mirroring alone gave
