"""The compiled clusters over the segment stage's neighbour graph are the k-d tree
clusters: the same labels, in the same order, for any subset."""

import numpy as np
from scipy import sparse

from rockcat.plugins.tof.neighbours import components, graph_components, pairs_within
from rockcat.plugins.tof.segment import central_cluster


def _cloud():
    rng = np.random.default_rng(3)
    blobs = [rng.normal(c, 0.04, (150, 3)) for c in ((0, 0, 4), (0.5, 0, 4), (0.2, 0.4, 4.1))]
    pts = np.concatenate(blobs + [rng.uniform((-0.3, -0.3, 3.8), (0.8, 0.7, 4.3), (200, 3))])
    i, j = pairs_within(pts, 0.075)
    return pts, sparse.csr_matrix((np.ones(len(i), bool), (i, j)), shape=(len(pts), len(pts)))


def test_graph_components_equal_the_kd_tree_components():
    pts, graph = _cloud()
    rng = np.random.default_rng(4)
    for _ in range(5):
        subset = np.sort(rng.choice(len(pts), 300, replace=False))
        a = components(pts, 0.075, subset)
        b = graph_components(graph.indptr, graph.indices, subset)
        assert a.max() >= 2  # several clusters: the test compares something
        np.testing.assert_array_equal(a, b)


def test_central_cluster_is_the_same_with_the_graph():
    pts, graph = _cloud()
    subset = np.arange(0, len(pts), 2)
    for seed in (0, 150, 1):  # in the subset, in it, not in it (the largest cluster)
        np.testing.assert_array_equal(central_cluster(pts, subset, 0.075, seed),
                                      central_cluster(pts, subset, 0.075, seed, graph))
