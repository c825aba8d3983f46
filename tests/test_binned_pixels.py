"""A product binned on board (PIXEL_AVERAGING in its label) gets its pixel parameters
scaled: lengths by 1/k, areas by 1/k^2; full-resolution frames keep the paper's."""

import pytest
import xarray as xr

from rockcat.plugin import sources
from rockcat.plugins.rover.classify import ClassifyParams
from rockcat.plugins.rover.pixels import scaled
from rockcat.plugins.rover.segment import SegmentParams
from rockcat.scan import scan_roots
from rockcat.synth.archive import synth


def test_pixel_parameters_follow_the_binning():
    binned = xr.Dataset(attrs={"pixel_scale": 0.5})
    c = scaled(ClassifyParams(), binned)
    assert (c.small_max_px, c.ring_px) == (200, 3)  # the paper's 800 px small objects, at 2 x 2
    s = scaled(SegmentParams(), binned)
    assert (s.spatial_radius, s.min_region) == (3.5, 50)
    assert scaled(ClassifyParams(), xr.Dataset()).small_max_px == 800


@pytest.mark.slow
def test_the_source_reads_the_binning_from_the_label(tmp_path):
    for size, k in ((1024, 1), (256, 4)):
        out = tmp_path / str(size)
        synth(out, 1, 0, seed=2, size=size)
        scene = scan_roots([out / "archive"], sources()).scenes[0]
        assert scene.meta["pixel_averaging"] == [k, k]
        state = sources()["mer"].load(scene)
        assert state.attrs.get("pixel_scale", 1.0) == 1 / k
