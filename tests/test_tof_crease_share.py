"""tof/classify's crease test: a cluster of fragments is not one boulder."""

import json

import numpy as np
import xarray as xr

from rockcat.plugins.tof.classify import ClassifyParams, run
from rockcat.plugins.tof.neighbours import concave_share
from tests.test_tof_concave_split import _caps


ONE = _caps([(0.15, 0.15)], 0.3)[:2]  # one 0.6 m boulder: points, normals
FOUR = _caps([(0.0, 0.0), (0.26, 0.0), (0.0, 0.26), (0.26, 0.26)], 0.15)[:2]  # four 0.3 m fragments


def test_one_convex_boulder_has_no_crease():
    assert concave_share(*ONE, 0.075, 10.0) < 0.02


def test_four_touching_fragments_meet_in_creases():
    assert concave_share(*FOUR, 0.075, 10.0) > 0.3


def _state(pts, nrm):
    """One candidate holding every point, scoring 2 sigma."""
    members = np.empty(1, dtype=object)
    members[0] = np.arange(len(pts))
    return xr.Dataset(
        {"cxyz": (("coarse", "xyz"), pts), "ccrease_normal": (("coarse", "xyz"), nrm),
         "score": (("size", "coarse"), np.full((1, len(pts)), 2.0)),
         "pile_score_std": (("size",), np.ones(1)),
         "cand_size": (("cand",), np.array([0.3])), "cand_points": (("cand",), members)},
        coords={"size": [0.3]}, attrs={"up": json.dumps([0.0, 0.0, 1.0])})


def test_the_crease_test_rejects_the_cluster_and_keeps_the_boulder():
    only = dict(min_protrusion_m=0.0, accept_protrusion_m=0.0, min_rise_ratio=0.0)  # this test alone
    p = ClassifyParams(max_crease_share=0.3, **only)
    assert run(_state(*ONE), p)["boulder"].values.max() == 1
    assert run(_state(*FOUR), p)["boulder"].values.max() == 0
    assert run(_state(*FOUR), ClassifyParams(max_crease_share=0.0, **only))["boulder"].values.max() == 1  # 0: off
