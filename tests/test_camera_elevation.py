"""The per-pixel ray elevation map equals the elevations of the CAHV model's rays."""

import numpy as np

from rockcat.camera import CAHV, elevation_map, quaternion_matrix


def _by_rays(model: CAHV, shape, to_level=None) -> np.ndarray:
    lines, samples = np.mgrid[0 : shape[0], 0 : shape[1]]
    r = model.rays(lines, samples)
    if to_level is not None:
        r = r @ np.asarray(to_level).T
    return np.degrees(np.arcsin(np.clip(-r[..., 2], -1, 1)))


def test_elevation_map_matches_the_rays():
    rng = np.random.default_rng(5)
    for _ in range(6):
        cam = CAHV.looking(rng.normal(0, 1, 3), rng.uniform(-180, 180), rng.uniform(-80, 30),
                           rng.uniform(300, 1500), 160, 120)
        level = quaternion_matrix(tuple(rng.normal(0, 1, 4)))
        for to_level in (None, level):
            got = elevation_map(cam, (120, 160), to_level)
            assert got.dtype == np.float32 and got.shape == (120, 160)
            np.testing.assert_allclose(got, _by_rays(cam, (120, 160), to_level), atol=1e-4)


def test_a_level_camera_sees_the_horizon_at_its_centre_row():
    cam = CAHV.looking(np.zeros(3), 0.0, 0.0, 500.0, 101, 101)
    el = elevation_map(cam, (101, 101))
    assert abs(el[50, 50]) < 1e-5
    assert el[0, 50] > 5 and el[100, 50] < -5  # top rows look up, bottom rows down (degrees)
