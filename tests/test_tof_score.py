"""The oversize score and the segmentation steps on analytic shapes."""

import numpy as np
from scipy import sparse

from rockcat.plugins.tof.neighbours import oversize_score, pairs_within
from rockcat.plugins.tof.segment import remove_bridges, watershed


def _grid(n=60, half=1.0):
    g = np.linspace(-half, half, n)
    x, y = np.meshgrid(g, g)
    return x.ravel(), y.ravel()


def test_hemisphere_scores_highest_at_its_top():
    r = 0.4
    x, y = _grid()
    d2 = x * x + y * y
    z = np.where(d2 < r * r, np.sqrt(np.clip(r * r - d2, 0, None)), 0.0)
    pts = np.c_[x, y, z]
    nrm = np.where((d2 < r * r)[:, None], pts / r, [0, 0, 1.0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    s = oversize_score(pts, nrm, r)
    top = np.argmax(z)
    assert np.argmax(s) == top or np.hypot(x[np.argmax(s)], y[np.argmax(s)]) < 0.05
    assert s[top] > 10 * np.abs(s[(d2 > 0.8)]).mean()


def test_plane_scores_about_zero():
    x, y = _grid()
    pts = np.c_[x, y, 0.2 * x]
    nrm = np.tile(np.array([-0.2, 0, 1.0]) / np.hypot(0.2, 1), (len(x), 1))
    s = oversize_score(pts, nrm, 0.3)
    inner = (np.abs(x) < 0.6) & (np.abs(y) < 0.6)
    assert np.abs(s[inner]).max() < 1e-6


def test_bowl_scores_negative():
    r = 0.4
    x, y = _grid()
    d2 = x * x + y * y
    z = np.where(d2 < r * r, -np.sqrt(np.clip(r * r - d2, 0, None)), 0.0)
    pts = np.c_[x, y, z]
    nrm = np.where((d2 < r * r)[:, None], -pts / r, [0, 0, 1.0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    s = oversize_score(pts, nrm, r)
    assert s[np.argmin(z)] < -10


def test_bridge_test_flags_a_thin_strip_between_two_blobs():
    rng = np.random.default_rng(0)
    blob1 = rng.normal([0, 0, 0], 0.05, (400, 3))
    blob2 = rng.normal([0.6, 0, 0], 0.05, (400, 3))
    strip = np.c_[np.linspace(0.12, 0.48, 12), np.zeros(12), np.zeros(12)]
    pts = np.vstack([blob1, blob2, strip])
    obj = np.arange(len(pts))
    kept = set(remove_bridges(pts, obj, 0.075, 1.5).tolist())
    in1, in2 = len(kept & set(range(400))), len(kept & set(range(400, 800)))
    assert min(in1, in2) == 0 and max(in1, in2) > 380  # one whole blob, the other cut off
    assert len(kept & set(range(800, 812))) <= 3  # at most the strip's end next to the blob


def test_watershed_stops_at_a_rise_of_more_than_10_percent():
    # a chain of points; score falls from 10 to 5, then rises 5 -> 5.4 (8 %) -> 6.0 (11 %)
    score = np.array([10, 8, 6, 5, 5.4, 6.0, 7.0])
    pts = np.c_[np.arange(7) * 0.05, np.zeros(7), np.zeros(7)]
    i, j = pairs_within(pts, 0.06)
    g = sparse.csr_matrix((np.ones(len(i), bool), (i, j)), shape=(7, 7))
    region = watershed(0, score, g.indptr, g.indices, np.zeros(7, bool), 0.10)
    assert sorted(region.tolist()) == [0, 1, 2, 3, 4]
