"""tof/classify: a candidate that holds most of a boulder already taken is that boulder."""

import json

import numpy as np
import xarray as xr

from rockcat.plugins.tof.classify import ClassifyParams, run


def _two_domes():
    """A level floor sampled every 2 cm with two hemispheres (radius 0.25 m, 0.6 m
    apart); returns points, their unit normals and each dome's point indices."""
    g = np.arange(-0.8, 1.4, 0.02)
    x, y = np.meshgrid(g, g)
    h = np.zeros_like(x)
    nrm = np.tile([0.0, 0.0, 1.0], (x.size, 1))
    domes = []
    for cx in (0.0, 0.6):
        r2 = ((x - cx) ** 2 + y**2) / 0.25**2
        h = np.where(r2 < 1, 0.25 * np.sqrt(np.clip(1 - r2, 0, None)), h)
        on = np.flatnonzero(r2.ravel() < 1)
        nrm[on] = np.column_stack([x.ravel()[on] - cx, y.ravel()[on], h.ravel()[on]]) / 0.25
        domes.append(on)
    return np.column_stack([x.ravel(), y.ravel(), h.ravel() + 4.0]), nrm, domes


def _state(pts, nrm, cands):
    """Candidates (size m, point indices), every point of a dome scoring 2 sigma."""
    sizes = sorted({s for s, _ in cands}, reverse=True)
    score = np.zeros((len(sizes), len(pts)))
    score[:, np.unique(np.concatenate([m for _, m in cands]))] = 2.0
    members = np.empty(len(cands), dtype=object)
    members[:] = [m for _, m in cands]
    return xr.Dataset(
        {"cxyz": (("coarse", "xyz"), pts.astype(np.float32)),
         "cnormal": (("coarse", "xyz"), nrm),
         "score": (("size", "coarse"), score),
         "pile_score_std": (("size",), np.ones(len(sizes))),
         "cand_size": (("cand",), np.array([s for s, _ in cands])),
         "cand_points": (("cand",), members)},
        coords={"size": sizes}, attrs={"up": json.dumps([0.0, 0.0, 1.0])})


def test_a_fuller_view_of_a_taken_boulder_joins_it():
    pts, nrm, (a, _) = _two_domes()
    part = a[pts[a, 0] < -0.03]  # 0.3 m feature size: under half the dome
    assert 0.3 < len(part) / len(a) < 0.5  # the paper's overlap rule alone keeps both
    label = run(_state(pts, nrm, [(0.3, part), (0.2, a)]), ClassifyParams())["boulder"].values
    assert label.max() == 1
    assert (label[a] == 1).all()


def test_a_neighbour_touching_a_taken_boulder_stays_a_boulder_of_its_own():
    pts, nrm, (a, b) = _two_domes()
    edge = a[pts[a, 0] > 0.2]  # a sliver of the first dome, next to the second
    assert 0 < len(edge) < 0.5 * len(a)
    label = run(_state(pts, nrm, [(0.3, a), (0.2, np.concatenate([b, edge]))]), ClassifyParams())["boulder"].values
    assert label.max() == 2
    assert (label[a] == 1).all() and (label[b] == 2).all()


def test_a_fuller_view_mostly_taken_already_still_joins():
    """The part taken first holds over half of the fuller view (max_overlap): the
    fuller view is still that boulder, and its free points join it (since 1.12)."""
    pts, nrm, (a, _) = _two_domes()
    part = a[pts[a, 0] < 0.03]
    assert 0.5 < len(part) / len(a) < 0.7
    label = run(_state(pts, nrm, [(0.3, part), (0.2, a)]), ClassifyParams())["boulder"].values
    assert label.max() == 1
    assert (label[a] == 1).all()
