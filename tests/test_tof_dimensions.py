"""Boulder dimensions from one viewpoint: the hidden back completed by mirroring, which
dimension that is, and which dimensions are lower bounds when part of the boulder is hidden."""

import numpy as np

from rockcat.plugins.tof.shape import completed_dims, lower_bounds, occluded_share, principal_dims, visible_dims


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
    for got, want in zip(done.dims, full):
        assert abs(got - want) / want < 0.1
    # the ellipsoid's 0.2-m semi-axis lies along z, about the line of sight: the height is
    # the depth, seen to about half of its 0.4 m
    assert done.depth_dimension == "height_m"
    assert 0.15 < done.depth_seen_m < 0.25
    assert visible_dims(front).depth_dimension == "height_m"
    assert abs(visible_dims(front).depth_seen_m - seen[2]) < 0.02


def test_a_face_receding_along_the_view_is_no_phantom_length():
    # a 0.3 x 0.3 m slab's top, its normal 70 deg off the line of sight (a fragment's
    # top seen at a grazing angle): doubling its 0.28 m of depth made it 0.56 m long
    g = np.linspace(-0.15, 0.15, 60)
    a, b = np.meshgrid(g, g)
    tilt = np.radians(70)
    face = np.column_stack([a.ravel(), b.ravel() * np.cos(tilt), 4.0 + b.ravel() * np.sin(tilt)])
    dims = completed_dims(face).dims
    assert dims[0] <= 0.31  # the slab's own length
    assert principal_dims(np.vstack([face, face + np.outer(2 * (np.percentile(face[:, 2], 95) - face[:, 2]),
                                                             [0, 0, 1])]))[0] > 0.4  # what mirroring alone gave


def _frame(h=60, w=80, ground=5.0):
    """A range image (m) of flat ground at ``ground`` m."""
    return np.full((h, w), ground)


def test_a_boulder_half_behind_a_nearer_one_is_occluded_and_its_silhouette_a_lower_bound():
    img = _frame()
    far = np.zeros(img.shape, bool)
    far[20:40, 20:40] = True
    img[far] = 4.5
    near = np.zeros(img.shape, bool)
    near[22:45, 34:55] = True  # in front of the far boulder's right side
    img[near] = 3.5
    far &= ~near  # what of the far boulder the sensor sees
    assert occluded_share(img, far, 0.05) > 0.2
    assert occluded_share(img, near, 0.05) == 0.0  # what is beside it lies behind it
    d = completed_dims(np.random.default_rng(0).normal(size=(50, 3)) * [0.2, 0.2, 0.05] + [0, 0, 4])
    assert lower_bounds(d, cut=True, mirrored=True) == ",".join(
        n for n in ("length_m", "width_m", "height_m") if n != d.depth_dimension)
    assert lower_bounds(d, cut=False, mirrored=True) == "none"
    assert lower_bounds(d, cut=False, mirrored=False) == d.depth_dimension


def test_a_boulder_on_the_pile_and_its_flying_pixels_are_not_occluded():
    # the pile rises toward the top of the frame (farther); the boulder sits on it, its
    # base continuous with the pile, its top edge against the pile behind with mixed
    # pixels halfway between the two
    h, w = 60, 80
    img = np.tile(np.linspace(5.0, 3.0, h)[:, None], (1, w))
    boulder = np.zeros((h, w), bool)
    boulder[25:40, 30:50] = True
    img[25:40, 30:50] -= np.linspace(0.3, 0.0, 15)[:, None]  # its face rises out of the pile toward the sensor
    img[24, 30:50] = 0.5 * (img[23, 30:50] + img[25, 30:50])  # mixed pixels along the top edge
    img[10, 10] = np.nan  # a dropout elsewhere
    assert occluded_share(img, boulder, 0.05) == 0.0


def test_a_slab_seen_on_its_edge_has_its_depth_flagged_a_lower_bound():
    """A silhouette three or more times as long as it is wide is a slab's edge: its
    breadth lies along the line of sight, and doubling the visible depth cannot give it."""
    from rockcat.plugins.tof.shape import Dimensions

    edge = Dimensions([0.47, 0.35, 0.12], "width_m", 0.175)  # the end-on slab's measurements
    assert lower_bounds(edge, cut=False, mirrored=True, edge_on_ratio=1 / 3) == "width_m"
    assert lower_bounds(edge, cut=False, mirrored=True, edge_on_ratio=0.0) == "none"
    assert lower_bounds(edge, cut=True, mirrored=True, edge_on_ratio=1 / 3) == "length_m,width_m,height_m"
    blocky = Dimensions([0.6, 0.5, 0.3], "height_m", 0.15)  # silhouette 0.6 x 0.5
    assert lower_bounds(blocky, cut=False, mirrored=True, edge_on_ratio=1 / 3) == "none"
