"""Dimensions across the line of sight add one pixel's footprint: a boulder's outermost
points are pixel centres, half a pixel inside its outline on either side, and at a
drawpoint's 6-8 m an SR4030 pixel spans 2.6-3.5 cm of a 0.4-0.6 m boulder."""

import numpy as np

from rockcat.plugins.tof.pixel_grid import pixel_pitch_rad
from rockcat.plugins.tof.shape import completed_dims, visible_dims

WIDTH, HEIGHT, FOV_DEG = 176, 144, 43.6


def _rays():
    """Unit rays of a pinhole sensor (optical axes: z forward), row-major."""
    f = (WIDTH / 2) / np.tan(np.radians(FOV_DEG / 2))
    u, v = np.meshgrid(np.arange(WIDTH) - (WIDTH - 1) / 2, np.arange(HEIGHT) - (HEIGHT - 1) / 2)
    r = np.column_stack([u.ravel(), v.ravel(), np.full(u.size, f)])
    return r / np.linalg.norm(r, axis=1, keepdims=True), 1.0 / f


def test_the_pixel_pitch_is_the_angle_between_neighbouring_rays():
    rays, pitch = _rays()
    keep = np.flatnonzero(np.random.default_rng(0).random(len(rays)) > 0.3)  # missing returns
    # a pinhole's pitch is 1 / f at the centre and shrinks toward the edges of the field
    assert 0.9 * pitch < pixel_pitch_rad(5.0 * rays[keep], keep, WIDTH, HEIGHT) <= pitch
    assert pixel_pitch_rad(5.0 * rays, np.arange(len(rays)), len(rays), 1) == 0.0  # unorganized: unknown


def test_a_disc_seen_face_on_measures_its_diameter():
    rays, pitch = _rays()
    rng_m, diameter = 7.0, 0.5
    pts = rays * (rng_m / rays[:, 2:3])  # a plane facing the sensor at 7 m
    disc = pts[np.hypot(pts[:, 0] - 0.3, pts[:, 1] + 0.2) <= diameter / 2]
    footprint = rng_m * pitch  # 3.4 cm
    for dims_of in (visible_dims, completed_dims):
        plain = sorted(dims_of(disc).dims, reverse=True)[:2] if dims_of is visible_dims else None
        with_pitch = dims_of(disc, footprint)
        across = [d for name, d in zip(("length_m", "width_m", "height_m"), with_pitch.dims)
                  if name != with_pitch.depth_dimension]
        assert all(abs(a - diameter) / diameter < 0.05 for a in across), across
        if plain is not None:
            assert all(p < diameter * 0.95 for p in plain)  # the 1-99 % range of pixel centres alone
