"""Crease normals far off (tof/preprocess): the tilt range noise gives a PCA normal is
predicted from the frame's noise and pixel pitch, and where it passes
``crease_noise_tilt_deg`` the crease normal is the wider one."""

import numpy as np

from rockcat.plugins.tof.open3d_threads import open3d
from rockcat.plugins.tof.preprocess import normal_noise_tilt_rad


def _plane_normal_tilt(range_m: float, noise_rel: float, pitch: float, radius: float, seed: int = 0) -> float:
    """Return the measured spread (radians, RMS) of PCA normals over ``radius`` of a
    plane facing the sensor at ``range_m``, sampled on a pixel grid with range noise."""
    rng = np.random.default_rng(seed)
    k = np.arange(-60, 61) * pitch
    u, v = np.meshgrid(k, k)
    rays = np.stack([u, v, np.ones_like(u)], -1).reshape(-1, 3)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    t = range_m / rays[:, 2] * (1 + noise_rel * rng.standard_normal(len(rays)))
    pts = rays * t[:, None]
    pc = open3d().geometry.PointCloud(open3d().utility.Vector3dVector(pts))
    pc.estimate_normals(open3d().geometry.KDTreeSearchParamRadius(radius))
    n = np.asarray(pc.normals)
    centre = np.abs(u.ravel()) + np.abs(v.ravel()) < 30 * pitch  # away from the grid's edge
    cos = np.clip(np.abs(n[centre, 2]), 0, 1)
    return float(np.sqrt(np.mean(np.arccos(cos) ** 2) / 2))  # per axis


def test_the_predicted_tilt_matches_noisy_planes():
    pitch, radius = np.radians(43.6 / 176), 0.07
    for range_m in (3.0, 5.0, 7.5):
        noise_rel = (0.003 + 0.0015 * range_m) / range_m  # the SR4030-like model at that range
        want = float(normal_noise_tilt_rad(range_m, noise_rel, pitch, radius))
        got = _plane_normal_tilt(range_m, noise_rel, pitch, radius)
        assert 0.6 * want < got < 1.6 * want, (range_m, got, want)
    # an SR4030 at 7.5 m: about 6 degrees, past the 5-degree limit; at 4 m well under it
    at = lambda r: np.degrees(normal_noise_tilt_rad(r, (0.003 + 0.0015 * r) / r, pitch, radius))  # noqa: E731
    assert 5.0 < at(7.5) < 8.0 and at(4.0) < 3.0
