"""The compiled h-maxima of the touching-rock split equal skimage's, pixel for pixel."""

import numpy as np
import pytest
from scipy import ndimage as ndi
from skimage.morphology import h_maxima as skimage_h_maxima

from rockcat.plugins.rover.extrema import h_maxima


@pytest.mark.parametrize("kind", ["plateaus", "noise", "smooth", "rock crop"])
def test_h_maxima_match_skimage(kind):
    rng = np.random.default_rng(11)
    for trial in range(150):
        shape = tuple(rng.integers(1, 48, 2))
        if kind == "plateaus":  # few grey levels: ties and diagonal-only contacts everywhere
            img = rng.integers(0, 3, shape)
        elif kind == "noise":
            img = rng.integers(0, 30, shape)
        elif kind == "smooth":
            img = np.round(ndi.gaussian_filter(rng.normal(0, 400, shape), 2)).astype(np.int64)
        else:  # the split's input: heights (mm) inside a component, 0 around it
            img = np.round(ndi.gaussian_filter(rng.normal(0, 300, shape), 3)).astype(np.int64)
            img = np.where(img > 20, img, 0)
        h = int(rng.integers(1, 12))
        img = img.astype(np.int32)
        np.testing.assert_array_equal(h_maxima(img, h), skimage_h_maxima(img, h), err_msg=f"{kind} trial {trial}")


def test_two_peaks_and_a_bump():
    img = np.zeros((9, 19), np.int32)
    img[4, 3], img[4, 15] = 100, 80  # two peaks apart
    img[4, 9] = 5  # a bump of 5 on the floor between them
    mask = h_maxima(img, 10)
    assert mask[4, 3] and mask[4, 15] and not mask[4, 9]
    assert mask.sum() == 2
    assert not h_maxima(img, 101).any()  # higher than the image's range: none


def test_h_maxima_refuse_floats_and_zero_height():
    with pytest.raises(TypeError, match="integer image"):
        h_maxima(np.zeros((3, 3)), 1)
    with pytest.raises(ValueError, match="h >= 1"):
        h_maxima(np.zeros((3, 3), np.int32), 0)
