"""Fitzgibbon ellipse fit, angularity and eccentricity on sampled ellipses."""

import numpy as np
import pytest

from rockcat.plugins.rover.ellipse import fit_ellipse


def _ellipse(a, b, theta_deg, x0=30.0, y0=-12.0, n=200):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    th = np.radians(theta_deg)
    x = x0 + a * np.cos(t) * np.cos(th) - b * np.sin(t) * np.sin(th)
    y = y0 + a * np.cos(t) * np.sin(th) + b * np.sin(t) * np.cos(th)
    return x, y


@pytest.mark.parametrize("a,b,theta", [(50, 20, 30), (5, 4, -60), (300, 100, 0), (10, 10, 0)])
def test_perfect_ellipse(a, b, theta):
    e = fit_ellipse(*_ellipse(a, b, theta))
    assert e.angularity < 1e-9
    assert abs(e.eccentricity - np.sqrt(1 - (b / a) ** 2)) < 0.01
    assert abs(e.a - a) < 1e-6 * a and abs(e.b - b) < 1e-6 * a
    assert abs(e.x0 - 30) < 1e-6 and abs(e.y0 + 12) < 1e-6
    if a != b:
        assert abs(((e.theta_deg - theta) + 90) % 180 - 90) < 1e-6


def test_noisy_ellipse_keeps_eccentricity_within_001():
    rng = np.random.default_rng(3)
    x, y = _ellipse(50, 20, 30)
    e = fit_ellipse(x + rng.normal(0, 0.5, x.size), y + rng.normal(0, 0.5, y.size))
    assert abs(e.eccentricity - np.sqrt(1 - 0.16)) < 0.01
    assert 0 < e.angularity < 0.05


def test_angularity_is_scale_free_and_larger_for_a_square():
    s = np.linspace(-1, 1, 50)
    sq = np.concatenate([np.c_[s, -np.ones(50)], np.c_[np.ones(50), s], np.c_[-s, np.ones(50)], np.c_[-np.ones(50), -s]])
    small = fit_ellipse(sq[:, 0] * 3, sq[:, 1] * 3).angularity
    big = fit_ellipse(sq[:, 0] * 3000, sq[:, 1] * 3000).angularity
    assert abs(small - big) < 1e-9
    assert small > 0.05


def test_too_few_points():
    assert fit_ellipse(np.arange(5.0), np.arange(5.0)) is None
