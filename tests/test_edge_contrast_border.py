"""merge's far-field edge test: where the image border cuts a rock there is no
outline to test, so the cut is left out of the rim the test reads."""

import numpy as np
from scipy import ndimage as ndi

from rockcat.plugins.rover.merge import edge_contrast, outline_band
from rockcat.plugins.rover.regions import image_gradient


def test_the_outline_band_leaves_out_the_image_border():
    rock = np.zeros((60, 80), bool)
    rock[:30, 20:60] = True  # cut by the top border
    band = outline_band(rock, 2)
    assert not band[:2, 24:56].any()  # the cut, away from the sides: no outline
    assert band[28:32, 20:60].all() and not band[24:27, 24:56].any()  # the lower side, 2 px both ways
    assert band[:28, 18:22].all() and band[:28, 58:62].all()  # the sides, up to the border
    inside = rock.copy()
    inside[:5] = False  # the same rock moved off the border: its top is outline
    assert outline_band(inside, 2)[3:7, 24:56].all()


def _soft_rock(centre_row: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A disc of radius 30 px, 12 grey levels brighter than soil, its rim blurred (a
    soft rim, as on Navcam frames), 3 grey levels of noise."""
    rng = np.random.default_rng(seed)
    rr, cc = np.mgrid[:120, :200]
    rock = (rr - centre_row) ** 2 + (cc - 100) ** 2 <= 30**2
    img = 110 + ndi.gaussian_filter(12.0 * rock, 2.0) + rng.normal(0, 3, rr.shape)
    return image_gradient(np.clip(img, 0, 255).astype(np.uint8)), rock.astype(np.int32)


def test_a_rock_cut_by_the_border_scores_as_the_rock_inside():
    ratios = []
    for seed in range(8):
        g_in, whole = _soft_rock(60, seed)
        g_cut, cut = _soft_rock(-20, seed)  # two thirds of it above the frame
        e_in = edge_contrast(g_in, whole, 1, ndi.find_objects(whole)[0])
        e_cut = edge_contrast(g_cut, cut, 1, ndi.find_objects(cut)[0])
        ratios.append(e_cut / e_in)
    # reading the cut as rim (interior pixels, no step) lowered it to 0.95 at the mean
    assert np.mean(ratios) > 0.99


def test_a_cut_rock_without_an_outline_still_fails():
    g, cut = _soft_rock(-20, 0)
    flat = np.full_like(g, np.median(g))  # no step: a range bump on soil
    assert edge_contrast(flat, cut, 1, ndi.find_objects(cut)[0]) < 2.5
