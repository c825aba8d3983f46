"""The pile is found before its boulders: the rock around it (``not_pile`` of
tof/preprocess) gives no seed and no candidate, and leaves the pile's score deviation
alone. Found only after the candidates, rough walls above the pile took every
candidate of a feature size and the boulder below them was never seeded."""

import json

import numpy as np
import xarray as xr

from rockcat.plugins.tof.neighbours import oversize_score
from rockcat.plugins.tof.score import ScoreParams
from rockcat.plugins.tof.score import run as score_run
from rockcat.plugins.tof.segment import SegmentParams
from rockcat.plugins.tof.segment import run as segment_run

UP = np.array([0.0, 0.0, 1.0])
SIZE = 0.3


def _dome(x, y, cx, cy, r):
    d2 = (x - cx) ** 2 + (y - cy) ** 2
    return np.sqrt(np.clip(r * r - d2, 0, None))


def _scene():
    """A level pile 3 m across with one 0.6 m boulder, and beside it a ledge of rock 1 m
    higher with six 0.3 m bumps (a wall's roughness): (points, normals, on the ledge)."""
    g = np.arange(-1.5, 1.5, 0.03)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    ledge = x < -0.5
    z = np.where(ledge, 1.0, 0.0) + _dome(x, y, 0.6, 0.0, 0.3)
    for cy in (-1.2, -0.7, -0.2, 0.3, 0.8, 1.3):
        z += np.where(ledge, _dome(x, y, -1.0, cy, 0.15), 0.0)
    pts = np.column_stack([x, y, z])
    gx, gy = np.gradient(z.reshape(len(g), len(g)), 0.03)
    nrm = np.column_stack([-gy.ravel(), -gx.ravel(), np.ones(x.size)])  # meshgrid: rows are y
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return pts, nrm, ledge


def _state(pts, nrm, not_pile=None):
    score = oversize_score(pts, nrm, SIZE)[None, :]
    data = {"cxyz": (("coarse", "xyz"), pts.astype(np.float32)),
            "cnormal": (("coarse", "xyz"), nrm.astype(np.float32)),
            "score": (("size", "coarse"), score.astype(np.float32))}
    if not_pile is not None:
        data["not_pile"] = (("coarse",), not_pile)
    state = xr.Dataset(data, coords={"size": [SIZE]}, attrs={"up": json.dumps(UP.tolist()), "coarse_voxel_m": 0.03})
    return state.assign(pile_score_std=(("size",), np.array([float(score.std())])))


def _candidates(state, max_objects):
    out = segment_run(state, SegmentParams(max_objects=max_objects, concavity_deg=0.0))
    return [np.asarray(m) for m in out["cand_points"].values]


def test_rock_around_the_pile_takes_no_seed_and_no_candidate():
    pts, nrm, ledge = _scene()
    boulder = np.flatnonzero(np.hypot(pts[:, 0] - 0.6, pts[:, 1]) < 0.25)

    def finds_boulder(cands):
        return any(np.isin(boulder, c).mean() > 0.8 for c in cands)

    # the ledge's bumps stand higher than the boulder and take the budget of the size
    assert not finds_boulder(_candidates(_state(pts, nrm), max_objects=3))
    cands = _candidates(_state(pts, nrm, not_pile=ledge), max_objects=3)
    assert finds_boulder(cands)
    assert not any(ledge[c].any() for c in cands)


def test_the_pile_score_deviation_leaves_the_rock_around_out():
    pts, nrm, ledge = _scene()
    state = _state(pts, nrm, not_pile=ledge).drop_vars(["score", "pile_score_std"])
    out = score_run(state, ScoreParams(feature_sizes=(SIZE,)))
    scores = out["score"].values[0].astype(float)
    assert np.isclose(out["pile_score_std"].values[0], scores[~ledge].std(), rtol=1e-5)
    assert not np.isclose(out["pile_score_std"].values[0], scores.std(), rtol=1e-2)
    without = score_run(state.drop_vars("not_pile"), ScoreParams(feature_sizes=(SIZE,)))
    assert np.isclose(without["pile_score_std"].values[0], scores.std(), rtol=1e-5)


def test_without_gravity_s_up_the_rock_around_is_not_searched_for():
    """Up estimated from the points (no pose) is the pile's mean surface normal: steepness
    against it says nothing of walls, so the search is skipped and the notes say why."""
    from rockcat.plugins.tof.preprocess import PreprocessParams
    from rockcat.plugins.tof.preprocess import run as preprocess_run

    from tests.test_tof_rock_around import UP as SENSOR_UP
    from tests.test_tof_rock_around import _scene as drawpoint

    pile, wall, roof = drawpoint()
    pts = np.vstack([pile, wall, roof])
    raw = xr.Dataset({"xyz": (("point", "xyz"), pts), "intensity": (("point",), np.full(len(pts), 1000.0)),
                      "raw_index": (("point",), np.arange(len(pts), dtype=np.int32))},
                     attrs={"up": json.dumps(SENSOR_UP.tolist()), "notes": [], "width": len(pts), "height": 1})
    p = PreprocessParams(fine_voxel_m=0.03)
    with_pose = preprocess_run(raw.assign_attrs(up_from="pose"), p)
    assert with_pose["not_pile"].values.mean() > 0.3
    estimated = preprocess_run(raw.assign_attrs(up_from="points"), p)
    assert not estimated["not_pile"].values.any()
    assert any(n.startswith("pile: the rock around it is not searched for") for n in estimated.attrs["notes"])
