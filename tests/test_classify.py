"""Classification: background, small objects, shadows, sky."""

import numpy as np
import xarray as xr

from rockcat.plugins.rover import classify


def _state(img8, seg, with_xyz=False):
    ds = xr.Dataset({
        "image8": (("y", "x"), img8.astype(np.uint8)),
        "segments": (("y", "x"), seg.astype(np.int32)),
        "image_dn": (("y", "x"), img8.astype(np.float32)),
    })
    if with_xyz:
        ds["xyz"] = (("y", "x", "xyz"), np.ones(img8.shape + (3,), np.float32))
    return ds


def test_shadow_small_and_large_objects():
    img = np.full((200, 200), 120.0)
    seg = np.zeros((200, 200), int)
    rng = np.random.default_rng(0)
    img += rng.normal(0, 6, img.shape)  # textured ground
    img[20:40, 20:40] = 20 + rng.normal(0, 3, (20, 20))  # dark, uniform, 400 px -> shadow
    seg[20:40, 20:40] = 1
    img[60:80, 60:80] = 200  # bright 400 px -> small-rock candidate
    seg[60:80, 60:80] = 2
    img[100:140, 100:140] = 180  # 1600 px -> large object
    seg[100:140, 100:140] = 3
    img[150:170, 20:40] = 30 + rng.normal(0, 25, (20, 20))  # dark but not uniform -> candidate
    seg[150:170, 20:40] = 4
    st = classify.run(_state(np.clip(img, 0, 255), seg, with_xyz=True), classify.ClassifyParams())
    assert st.attrs["background_region"] == 0
    assert st["shadow"].values[30, 30] and not st["shadow"].values[70, 70]
    assert st["small_cand"].values[70, 70] > 0
    assert st["small_cand"].values[160, 30] > 0
    assert st["small_cand"].values[30, 30] == 0
    pf = st["pf_objects"].values
    assert pf[120, 120] > 0 and pf[30, 30] > 0 and pf[70, 70] == 0


def test_sky_is_never_background_or_rock():
    # top 40 % smooth bright sky (the largest region), textured ground below
    rng = np.random.default_rng(1)
    img = np.empty((200, 200))
    img[:80] = 230 + rng.normal(0, 0.5, (80, 200))
    img[80:] = 110 + rng.normal(0, 12, (120, 200))
    seg = np.zeros((200, 200), int)
    seg[80:] = 1
    seg[120:130, 50:60] = 2  # a small object on the ground
    img[120:130, 50:60] = 200
    st = classify.run(_state(np.clip(img, 0, 255), seg), classify.ClassifyParams())
    assert st["sky"].values[:80].all() and not st["sky"].values[80:].any()
    assert st.attrs["background_region"] == 1  # the ground, not the (larger) sky
    assert st["small_cand"].values[:80].max() == 0


def test_sky_below_missing_rows_beside_a_dark_hill():
    # PDS frames can start with rows of missing data; a dark hillside also reaches the top
    rng = np.random.default_rng(2)
    img = 110 + rng.normal(0, 12, (200, 200))  # textured ground
    seg = np.full((200, 200), 3)
    img[6:60, 100:] = 225 + rng.normal(0, 0.5, (54, 100))  # smooth bright sky, upper right
    seg[6:60, 100:] = 1
    img[6:60, :100] = 80 + rng.normal(0, 2, (54, 100))  # a smooth dark hill, upper left
    seg[6:60, :100] = 2
    seg[:6] = 0  # missing rows
    st = _state(np.clip(img, 0, 255), seg)
    dn = st["image_dn"].values
    dn[:6] = np.nan
    st = classify.run(st, classify.ClassifyParams())
    sky = st["sky"].values
    assert sky[10:60, 100:].all()
    assert not sky[10:60, :100].any() and not sky[:6].any() and not sky[60:].any()
