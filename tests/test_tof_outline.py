"""tof/outline: the pixels of a boulder's limb that the segmentation leaves out join it;
what lies past the limb or in front of the boulder, a surface going on past the ring,
pixels beside two boulders and blocked points do not."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.plugins.tof.outline import outline_ring
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from tests.hard_cases import boulder, pile_face, sensor_at, write_case
from tests.test_tof_pipeline import _iou

PITCH = 0.0043  # rad, an SR4030's
SLOPE = PITCH * np.tan(np.radians(80.0))  # per metre of range: 2.4 cm of step at 1 m


def _dome(n=41, r_px=10, centre_m=4.6, back_m=5.2):
    """Return (range image of a dome of ``r_px`` pixels' radius in front of a plane at
    ``back_m``, the dome's pixels): the dome's surface recedes towards its limb."""
    yy, xx = np.mgrid[:n, :n] - n // 2
    rho = np.hypot(yy, xx) / r_px
    dome = rho <= 1.0
    rng = np.full((n, n), back_m)
    rng[dome] = centre_m + 0.3 * (1 - np.sqrt(np.clip(1 - rho[dome] ** 2, 0, 1)))
    return rng, dome, rho


def test_the_limb_ring_joins_and_the_pile_behind_does_not():
    rng, dome, rho = _dome()
    label = (rho <= 0.9).astype(np.int32)  # the segmentation stopped a pixel inside the limb
    out = outline_ring(label, rng, np.ones_like(dome), SLOPE)
    ring = dome & (label == 0)
    assert ring.any()
    # the dome's own last pixels: a little farther than the pixel beside them, within the slope
    joined = (out == 1) & (label == 0)
    assert joined.sum() > 0.5 * ring.sum()
    assert (out[~dome] == 0).all()  # the plane 0.3-0.6 m behind the limb stays out
    # one ring only: nothing two pixels out from the old footprint
    assert not ((out == 1) & ~ndi.binary_dilation(label == 1, np.ones((3, 3), bool))).any()


def _edge(ring_m, past_m=5.6):
    """Return (labels, ranges) of a boulder filling columns 0-2 at 5.0 m, column 3 at
    ``ring_m`` and what lies past it at ``past_m`` (a number, or one per column 4-8)."""
    label = np.zeros((5, 9), np.int32)
    label[:, :3] = 1
    rng = np.full((5, 9), 5.0)
    rng[:, 3] = ring_m
    rng[:, 4:] = past_m
    return label, rng


def test_nearer_pixels_a_surface_going_on_blocked_pixels_and_pixels_between_two_boulders_stay_out():
    free = np.ones((5, 9), bool)
    label, rng = _edge(5.01)  # 1 cm farther than the boulder, 0.6 m to what is behind: its limb
    assert (outline_ring(label, rng, free, SLOPE)[:, 3] == 1).all()
    assert (outline_ring(label, rng, free, SLOPE)[:, 4:] == 0).all()  # one ring only
    label, rng = _edge(4.8)  # nearer than the boulder beside it: in front of it
    assert (outline_ring(label, rng, free, SLOPE)[:, 3] == 0).all()
    label, rng = _edge(5.01, 5.02 + 0.01 * np.arange(5))  # a surface going on past it: the pile it meets, a wall
    assert (outline_ring(label, rng, free, SLOPE)[:, 3] == 0).all()
    label, rng = _edge(5.01)
    blocked = free.copy()
    blocked[2, 3] = False  # dirt or the rock around the pile
    assert outline_ring(label, rng, blocked, SLOPE)[:, 3].tolist() == [1, 1, 0, 1, 1]
    # a pixel beside both boulders joins neither
    label2 = np.zeros((3, 3), np.int32)
    label2[:, 0], label2[:, 2] = 1, 2
    out2 = outline_ring(label2, np.full((3, 3), 5.0), np.ones((3, 3), bool), SLOPE)
    assert (out2[:, 1] == 0).all()
    # no return, no pixel; with no return past it, a ring pixel is a limb
    rng3 = np.full((3, 3), 5.0)
    rng3[1, 1] = np.nan
    rng3[:, 2] = np.nan
    label3 = np.zeros((3, 3), np.int32)
    label3[:, 0] = 1
    out3 = outline_ring(label3, rng3, np.ones((3, 3), bool), SLOPE)
    assert out3[1, 1] == 0 and (out3[[0, 2], 1] == 1).all()


@pytest.mark.slow
def test_the_pixels_a_far_boulders_limb_adds_are_its_own(tmp_path):
    """Through the whole pipeline, the 0.9 m boulder at 7.5 m of tests/test_tof_hard_cases.py:
    with its limb, its footprint matches its truth better, and the pixels added are the
    boulder's own."""
    face = pile_face()
    truth = write_case(tmp_path, 1, face, [boulder(face[3], 0.0, 3.0, (0.9, 0.8, 0.6), 0.3)],
                       *sensor_at(4.5, 2.2, (0, 3.0, -2.0)))
    (scene,) = tof.scan(tmp_path / "archive", list_files(tmp_path / "archive"))
    tb = set(truth["boulders"][0]["point_indices"])
    found = {}
    for on in (False, True):
        state, _ = run_pipeline(scene, resolve({"tof": {"shape": {"outline_ring": on}}}))
        found[on] = max((set(np.asarray(p).tolist()) for p in state["point_indices"].values),
                        key=lambda d: _iou(tb, d))
    added = found[True] - found[False]
    assert found[False] <= found[True] and len(added) >= 5
    assert len(added & tb) >= 0.8 * len(added)
    assert _iou(tb, found[True]) > _iou(tb, found[False])
