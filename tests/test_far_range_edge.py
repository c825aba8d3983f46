"""Beyond 10 m a range bump is a rock only with an outline in the image (merge's edge test)."""

import numpy as np

from rockcat.plugins.rover import merge, planefit
from boxes_scene import PAPER
from boxes_scene import boxes_scene as _scene


def _with_image(state, rock_step: float, seed: int = 0):
    """Give the scene an 8-bit image: textured soil, and the box brighter by ``rock_step``."""
    rng = np.random.default_rng(seed)
    img = 110 + rng.normal(0, 4, state["segments"].shape)
    img[state["segments"].values > 0] += rock_step
    return state.assign(image8=(("y", "x"), np.clip(img, 0, 255).astype(np.uint8)))


def _rocks(x0: float, rock_step: float) -> int:
    state = _with_image(_scene([(80, 120, 80, 120, 0.15)], x0=x0), rock_step)
    return int(merge.run(planefit.run(state, PAPER), merge.MergeParams())["rocks"].values.max())


def test_far_bump_with_an_outline_is_a_rock():
    assert _rocks(x0=12.0, rock_step=40.0) == 1


def test_far_bump_without_an_outline_is_noise():
    assert _rocks(x0=12.0, rock_step=0.0) == 0


def test_near_bumps_need_no_outline():
    assert _rocks(x0=4.0, rock_step=0.0) == 1


def test_edge_contrast_values():
    lab = np.zeros((60, 60), np.int32)
    lab[20:40, 20:40] = 1
    rng = np.random.default_rng(1)
    soil = 100 + rng.normal(0, 4, lab.shape)
    from scipy import ndimage as ndi

    flat = ndi.gaussian_gradient_magnitude(soil, 1.0)
    step = ndi.gaussian_gradient_magnitude(soil + 40 * (lab > 0), 1.0)
    sl = ndi.find_objects(lab)[0]
    assert merge.edge_contrast(flat, lab, 1, sl) < 1.5  # texture alone: about 1
    assert merge.edge_contrast(step, lab, 1, sl) > 5.0  # a 40-level step on 4-level texture
