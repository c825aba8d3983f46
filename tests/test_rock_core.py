"""A rock on a gentle swell is cut to the rock; a rock alone stays whole (plane-fit's core)."""

from dataclasses import replace

import numpy as np

from rockcat.plugins.rover.planefit import PlaneFitParams, protruding_core

CAMERA = np.zeros(3)


def _grid(shape=(160, 200), cell=0.01, x0=4.0):
    """Return (X, Y) of a top-down grid of ``cell`` m pixels, rows along the line of sight."""
    r, c = np.mgrid[0 : shape[0], 0 : shape[1]]
    return x0 + r * cell, (c - shape[1] / 2) * cell


def _dome(x, y, cx, cy, radius, height):
    return height * np.sqrt(np.clip(1 - ((x - cx) ** 2 + (y - cy) ** 2) / radius**2, 0, None))


def _component(h, x, y, threshold):
    xyz = np.stack([x, y, -h], axis=-1)  # Z down
    rr, cc = np.nonzero(h > threshold)
    return rr, cc, xyz


def _iou(rr, cc, mask):
    got = np.zeros(mask.shape, bool)
    got[rr, cc] = True
    return (got & mask).sum() / (got | mask).sum()


def test_a_rock_on_a_swell_is_cut_to_the_rock():
    x, y = _grid()
    cx, cy = 4.8, 0.0
    swell = 0.045 * np.exp(-((x - cx + 0.1) ** 2 + (y - cy - 0.2) ** 2) / (2 * 0.3**2))  # 1.4 m wide, 4.5 cm
    rock = _dome(x, y, cx, cy, 0.15, 0.14)  # 0.30 m wide, 0.14 m high
    h = np.maximum(swell, rock)
    rr, cc, xyz = _component(h, x, y, 0.02)
    p = PlaneFitParams()
    truth = rock > 0
    assert _iou(rr, cc, truth) < 0.35  # the raised component is mostly swell
    core_r, core_c = protruding_core(rr, cc, h, xyz, CAMERA, 0.02, p)
    assert _iou(core_r, core_c, truth) > 0.8
    # off, the component is returned as it is
    off = protruding_core(rr, cc, h, xyz, CAMERA, 0.02, replace(p, core_levels=0))
    assert off[0].size == rr.size


def test_a_rock_alone_stays_whole():
    x, y = _grid()
    rng = np.random.default_rng(3)
    for h in (_dome(x, y, 4.8, 0.0, 0.2, 0.12) + rng.normal(0, 0.002, x.shape),  # a dome
              np.where((np.abs(x - 4.8) < 0.15) & (np.abs(y) < 0.2), 0.1, 0.0)):  # a block
        rr, cc, xyz = _component(h, x, y, 0.02)
        core_r, core_c = protruding_core(rr, cc, h, xyz, CAMERA, 0.02, PlaneFitParams())
        assert core_r.size == rr.size


def test_a_rock_with_a_knob_keeps_its_body():
    # a broad rock with a small knob on its top: the knob rises little above the body's
    # upper levels for its width, so the body is kept (at least most of it)
    x, y = _grid()
    body = _dome(x, y, 4.8, 0.0, 0.25, 0.15)
    knob = _dome(x, y, 4.8, 0.05, 0.05, 0.03)
    h = body + knob
    rr, cc, xyz = _component(h, x, y, 0.02)
    core_r, _ = protruding_core(rr, cc, h, xyz, CAMERA, 0.02, PlaneFitParams())
    assert core_r.size >= 0.9 * rr.size
