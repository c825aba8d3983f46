"""tof/classify's false-candidate test (McKinnon & Marshall): a candidate is a boulder
when its mean score exceeds 1 sigma of the pile, and the optional hard cutoff."""

from dataclasses import replace

from rockcat.plugins.tof.classify import ClassifyParams, run
from tests.test_tof_same_boulder import _state, _two_domes


def _boulders(params, pile_std=1.0):
    pts, nrm, (a, _) = _two_domes()
    state = _state(pts, nrm, [(0.3, a)])  # the dome scores 2 everywhere
    state["pile_score_std"] = state["pile_score_std"] * pile_std
    return int(run(state, params)["boulder"].values.max())


def test_the_mean_score_must_pass_one_sigma_of_the_pile():
    p = ClassifyParams(accept_protrusion_m=0.0)  # the paper's test alone decides
    assert _boulders(p) == 1  # 2 > 1 sigma
    assert _boulders(p, pile_std=2.5) == 0  # 2 < 1 sigma
    assert _boulders(replace(p, sigma_factor=0.5), pile_std=2.5) == 1


def test_the_optional_hard_cutoff():
    p = ClassifyParams(accept_protrusion_m=0.0)
    assert _boulders(replace(p, min_mean_score=1.5)) == 1
    assert _boulders(replace(p, min_mean_score=2.5)) == 0
