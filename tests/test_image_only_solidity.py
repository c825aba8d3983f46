"""Image-only path: a rock is a compact body. A bright patch with a bite out of its
outline (solidity 0.83, such as an albedo patch of soil) is not reported at the default
``min_solidity`` 0.85, while a round rock of the same brightness is; at the former 0.8
both were reported."""

import numpy as np
import xarray as xr
from skimage.measure import regionprops

from rockcat.plugins.rover import classify, segment


def _best_iou(lab, mask):
    ids, counts = np.unique(lab[mask], return_counts=True)
    best = ids[np.argmax(np.where(ids > 0, counts, 0))]
    return float(((lab == best) & mask).sum() / ((lab == best) | mask).sum()) if best else 0.0


def test_a_concave_patch_is_not_a_rock_but_a_round_one_is():
    rng = np.random.default_rng(5)
    h, w = 200, 300
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    img = 95 + 0.12 * xx + 10 * np.sin(yy / 23.0) + rng.normal(0, 2.0, (h, w))  # soil ramp and waves
    patch = (np.hypot(yy - 100, xx - 150) < 24) & ~(np.hypot(yy - 100, xx - 168) < 12)
    rock = np.hypot(yy - 100, xx - 60) < 20
    assert 0.82 < regionprops(patch.astype(int))[0].solidity < 0.85
    for m in (patch, rock):
        img[m] = 150 + rng.normal(0, 3.0, m.sum())
    state = segment.run(xr.Dataset({"image_dn": (("y", "x"), img.astype(np.float32))}), segment.SegmentParams())

    lab = classify.run(state, classify.ClassifyParams(detect_sky=False, image_method="grouping"))["small_cand"].values
    assert _best_iou(lab, rock) > 0.9
    assert _best_iou(lab, patch) == 0.0
    lab_08 = classify.run(state, classify.ClassifyParams(detect_sky=False, min_solidity=0.8, image_method="grouping"))["small_cand"].values
    assert _best_iou(lab_08, patch) > 0.9
