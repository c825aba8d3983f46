"""A rock the top border of the frame cuts shows its base and front face only: its
visible top is low for its width, so the swell test would drop it; the steepness of
its face keeps it (plane-fit's ``cut_min_slope``), and a swell of soil cut the same
way is still dropped."""

from dataclasses import replace

import numpy as np

from rockcat.plugins.rover.planefit import PlaneFitParams, _scene_ground, front_slope
from rockcat.plugins.rover.terrain import GroundModel

H, W = 60, 160
CAMERA = np.zeros(3)
ROWS, COLS = np.mgrid[0:H, 0:W]
Y = (COLS - W / 2) * 0.003  # 3 mm pixels across the line of sight
D_GROUND = 4.0 + (H - 1 - ROWS) * 0.01  # row 0 is the far edge of the view
BODY = (COLS >= 20) & (COLS < 140)  # 0.36 m across


def _face(top_row: int) -> tuple[np.ndarray, np.ndarray]:
    """Heights (m) and points of a rock's front face: 12 rows rising 4 mm each from
    1 cm, standing at the distance of its foot, its upper rows from ``top_row``."""
    h = np.zeros((H, W))
    d = D_GROUND.copy()
    face = BODY & (ROWS >= top_row) & (ROWS < top_row + 13)
    h[face] = 0.01 + (top_row + 12 - ROWS[face]) * 0.004
    d[face] = 4.0 + (H - 1 - (top_row + 12)) * 0.01
    if top_row > 0:  # the rock's top, in view: flat, 0.1 m deep
        lid = BODY & (ROWS < top_row) & (ROWS >= top_row - 10)
        h[lid] = h[face].max()
        d[lid] = d[face][0] + (top_row - ROWS[lid]) * 0.01
    return h, np.stack([d, Y, -h], axis=-1)


def _swell() -> tuple[np.ndarray, np.ndarray]:
    """A swell of soil 0.36 m across rising 4.5 cm over its 0.6 m to the far edge."""
    h = np.where(BODY, 0.00075 * (H - 1 - ROWS), 0.0)
    return h, np.stack([D_GROUND, Y, -h], axis=-1)


def _found(h: np.ndarray, xyz: np.ndarray, p: PlaneFitParams) -> int:
    gm = GroundModel(h.astype(np.float32), np.full((H, W), 0.004, np.float32))
    comps = list(_scene_ground(xyz, np.zeros((H, W), bool), CAMERA, gm, (H, W), p))
    return sum(rr.size for _, rr, _, _ in comps)


def test_front_slope_of_a_face_and_of_a_swell():
    h, xyz = _face(0)
    rr, cc = np.nonzero(h > 0.02)
    assert front_slope(rr, cc, h, xyz, CAMERA) > 1.0  # a vertical face
    h, xyz = _swell()
    rr, cc = np.nonzero(h > 0.02)
    assert abs(front_slope(rr, cc, h, xyz, CAMERA) - 0.075) < 0.01


def test_a_rock_cut_by_the_top_border_is_kept():
    p = PlaneFitParams()
    h, xyz = _face(0)  # 5.8 cm at the border, 0.36 m across: under 0.2 x its width
    assert _found(h, xyz, p) > 0.8 * (h > 0.02).sum()
    assert _found(h, xyz, replace(p, cut_min_slope=0.0)) == 0  # the swell test alone drops it


def test_a_swell_cut_by_the_top_border_is_dropped():
    h, xyz = _swell()
    assert _found(h, xyz, PlaneFitParams()) == 0


def test_the_same_low_rock_in_full_view_takes_the_swell_test():
    h, xyz = _face(20)  # its top in view: 5.8 cm high and 0.36 m wide is a low sheet
    assert _found(h, xyz, PlaneFitParams()) == 0
