"""Mean-shift segmentation: known answers on constructed images."""

import numpy as np

from rockcat.plugins.rover.meanshift import mean_shift_filter, segment


def test_two_region_image_gives_two_regions():
    img = np.full((60, 80), 50, np.uint8)
    img[:, 40:] = 150
    rng = np.random.default_rng(0)
    noisy = np.clip(img + rng.normal(0, 1.5, img.shape), 0, 255).astype(np.uint8)
    lab = segment(noisy)
    assert lab.max() + 1 == 2
    assert len(np.unique(lab[:, :38])) == 1 and len(np.unique(lab[:, 42:])) == 1
    assert lab[0, 0] != lab[0, -1]


def test_small_regions_are_pruned_into_neighbours():
    img = np.full((60, 60), 100, np.uint8)
    img[10:15, 10:15] = 200  # 25 px < 50 px minimum region
    img[30:50, 30:50] = 20  # 400 px kept
    lab = segment(img, min_region=50)
    assert lab.max() + 1 == 2
    assert lab[12, 12] == lab[0, 0]
    assert lab[40, 40] != lab[0, 0]


def test_filter_converges_to_region_modes():
    img = np.full((40, 40), 80, np.uint8)
    img[:, 20:] = 120
    f = mean_shift_filter(img)
    assert np.allclose(f[:, :15], 80, atol=0.5)
    assert np.allclose(f[:, 25:], 120, atol=0.5)


def test_deterministic():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 255, (64, 64)).astype(np.uint8)
    assert np.array_equal(segment(img), segment(img))
