"""The compiled ring contrast of rover/classify equals the dilation it replaces."""

import numpy as np
from scipy import ndimage as ndi

from rockcat.plugins.rover.regions import ring_contrast


def _by_dilation(seg, ids, img, bg, ring_px):
    """The reference: a ``ring_px``-iteration cross dilation of each region's bounding box."""
    objs = ndi.find_objects(seg + 1)
    out = np.full(len(ids), np.nan)
    for q, r in enumerate(ids):
        sl = objs[r] if r < len(objs) else None
        if sl is None:
            continue
        r0, r1 = max(sl[0].start - ring_px, 0), min(sl[0].stop + ring_px, seg.shape[0])
        c0, c1 = max(sl[1].start - ring_px, 0), min(sl[1].stop + ring_px, seg.shape[1])
        inside = seg[r0:r1, c0:c1] == r
        ring = ndi.binary_dilation(inside, iterations=ring_px) & ~inside & bg[r0:r1, c0:c1]
        if ring.sum() < 10:
            continue
        v = img[r0:r1, c0:c1]
        out[q] = abs(v[inside].mean() - v[ring].mean()) / max(v[ring].std(), 2.0)
    return out


def test_ring_contrast_matches_the_dilated_ring():
    rng = np.random.default_rng(3)
    seg = ndi.median_filter(rng.integers(0, 80, (240, 200)).astype(np.int32), 9)
    img = (seg * 3 % 255 + rng.normal(0, 5, seg.shape)).clip(0, 255)
    bg = (seg % 3 == 0) | (rng.random(seg.shape) < 0.3)
    ids = np.arange(int(seg.max()) + 2)  # the last id is absent
    want = _by_dilation(seg, ids, img, bg, 6)
    got = ring_contrast(seg, ids, img, bg, 6)
    assert np.isfinite(want).sum() > 10 and (want > 1.5).any() and (want <= 1.5).any()
    assert np.array_equal(np.isnan(want), np.isnan(got))
    np.testing.assert_allclose(got[np.isfinite(want)], want[np.isfinite(want)], rtol=1e-12)


def test_a_bright_disc_on_dark_ground_stands_out():
    yy, xx = np.mgrid[:60, :60]
    seg = ((yy - 30) ** 2 + (xx - 30) ** 2 < 100).astype(np.int32)
    img = np.where(seg == 1, 200.0, 50.0)
    c = ring_contrast(seg, np.array([1]), img, seg == 0, 6)
    assert c[0] == (200 - 50) / 2.0  # flat ring: std floored at 2 grey levels
