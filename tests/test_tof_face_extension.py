"""Flat-face extension (tof/shape): a boulder's flat face cut off by the curvature score
is grown back, and the growth stays on that face — it cannot drift over a smoothly
curving pile step by step."""

import numpy as np

from rockcat.plugins.tof.shape import extend_faces

LINK = 0.075
AGREE = 0.99  # the stage's default: within 8.1 degrees


def _grid(step: float = 0.03, half: float = 0.6):
    g = np.arange(-half, half + 1e-9, step)
    x, y = np.meshgrid(g, g)
    return x.ravel(), y.ravel()


def test_a_cut_off_flat_face_grows_back_and_stops_at_its_edge():
    x, y = _grid()
    bent = x > 0.3  # beyond x = 0.3 m the surface turns down by 30 degrees
    z = np.where(bent, -(x - 0.3) * np.tan(np.radians(30)), 0.0)
    pts = np.column_stack([x, y, z])
    nrm = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    nrm[bent] = [np.sin(np.radians(30)), 0.0, np.cos(np.radians(30))]
    label = np.where(x < 0, 1, 0)
    out = extend_faces(pts, nrm, label, LINK, AGREE, 50)
    assert (out[~bent] == 1).all()  # the whole flat face
    assert (out[bent] == 0).all()  # not the face beyond the 30-degree edge


def test_growth_does_not_drift_over_a_smooth_dome():
    """A patch on a 1 m sphere: neighbours' normals differ by ~4 deg per link, under the
    8.1-degree test, so growth compared with its own freshly grown points would run
    over the whole dome; compared with the face it grew from, it stops within ~8 deg."""
    x, y = _grid(half=0.9)
    r = 1.0
    keep = x**2 + y**2 < 0.85**2
    x, y = x[keep], y[keep]
    z = np.sqrt(r**2 - x**2 - y**2)
    pts = np.column_stack([x, y, z])
    nrm = pts / r
    label = np.where(x**2 + y**2 < 0.1**2, 1, 0)
    out = extend_faces(pts, nrm, label, LINK, AGREE, 50)
    grown = (out == 1) & (label == 0)
    assert grown.any()  # it grows a little
    tilt = np.degrees(np.arccos(nrm[out == 1] @ [0.0, 0.0, 1.0]))
    assert tilt.max() < 6 + 2 * 8.1  # the patch's rim (~6 deg) plus about one face tolerance
    assert (out == 1).mean() < 0.25  # not over the dome


def test_growth_stops_at_points_found_to_be_dirt():
    """A flat face running on into a dirt mound's points (rejected by the intensity
    test, ``blocked``): the boulder grows over its own face up to the dirt, not onto it."""
    x, y = _grid()
    pts = np.column_stack([x, y, np.zeros_like(x)])
    nrm = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    label = np.where(x < -0.3, 1, 0)
    dirt = x > 0.2
    out = extend_faces(pts, nrm, label, LINK, AGREE, 50, blocked=dirt)
    assert (out[~dirt] == 1).all()
    assert (out[dirt] == 0).all()
    assert (extend_faces(pts, nrm, label, LINK, AGREE, 50) == 1).all()  # unblocked: the whole plane
