"""The physical-sense check of rover measurements (column ``quality``) and what the
size-frequency analysis does with it: a sub-millimetre "rock" 1 px wide at 1.8 m (the
demo's large-method artefact) is flagged, and left out of the SFD with its count said."""

import json

import numpy as np
import pytest
import xarray as xr

from catalog_rows import PART, rocks_table, scene_row
from rockcat.camera import CAHV
from rockcat.catalog.quality import OK, check, pixel_scale
from rockcat.catalog.rows import rocks_table as state_rows
from rockcat.catalog.sfd import from_catalog
from rockcat.catalog.store import Catalog
from rockcat.scene import Scene

NAVCAM_FOCAL_PX = 1236.0  # a 1024-px, 45-degree Navcam


def test_a_one_pixel_sliver_of_a_fifth_of_a_millimetre_is_flagged():
    # range 1.79 m: a pixel spans 1.45 mm; the demo's rock: 1 x 30 px, 0.18 mm wide
    flags, scale = check([1.789], [0.000177], [1], [30], NAVCAM_FOCAL_PX)
    assert scale[0] == pytest.approx(1.789 / NAVCAM_FOCAL_PX)
    assert flags == ["footprint_too_thin,size_vs_footprint"]


def test_measurements_that_agree_with_the_footprint_pass_and_missing_ones_are_not_judged():
    r = np.array([2.0, 10.0, 20.0, np.nan, 5.0])
    wpx = np.array([40, 12, 6, 10, 30])
    s = pixel_scale(r, NAVCAM_FOCAL_PX)
    width = wpx * s * np.array([0.87, 0.5, 1.3, 1.0, np.nan])  # the spread stereo gives
    flags, _ = check(r, width, wpx, wpx, NAVCAM_FOCAL_PX)
    assert flags == [OK, OK, OK, None, None]
    too_big, _ = check([5.0], [5.0 * 30 / NAVCAM_FOCAL_PX * 5], [30], [30], NAVCAM_FOCAL_PX)
    assert too_big == ["size_vs_footprint"]


def _state(width_m, cols, camera=True) -> xr.Dataset:
    n = len(width_m)
    st = xr.Dataset({
        "range_m": ("rock", np.full(n, 1.8)), "width_m": ("rock", np.asarray(width_m, float)),
        "diameter_m": ("rock", np.asarray(width_m, float)),
        "bbox_row_min": ("rock", np.full(n, 100)), "bbox_row_max": ("rock", np.full(n, 129)),
        "bbox_col_min": ("rock", np.full(n, 200)), "bbox_col_max": ("rock", 200 + np.asarray(cols) - 1),
    })
    st["xyz"] = (("y", "x", "c"), np.zeros((2, 2, 3)))  # a scene with range data
    if camera:
        st.attrs["camera"] = json.dumps(CAHV.looking([0, 0, -1.5], 0, -30, NAVCAM_FOCAL_PX, 1024, 1024).to_dict())
    return st


def test_rows_carry_the_flag_and_the_pixel_scale():
    scene = Scene("MER2:X", "rover", "mer", "/r", ("x.img",), "h")
    t = state_rows(_state([0.000177, 0.05], [1, 40]), scene, "p", "r1")
    assert t.column("quality").to_pylist() == ["footprint_too_thin,size_vs_footprint", OK]
    assert t.column("pixel_scale_m").to_pylist() == pytest.approx([1.8 / NAVCAM_FOCAL_PX] * 2)
    plain = state_rows(_state([0.05], [40], camera=False), scene, "p", "r1")
    assert plain.column("quality").to_pylist() == [None]  # no camera model: nothing to check against


def test_the_sfd_leaves_flagged_rocks_out_and_says_how_many(tmp_path):
    cat = Catalog(tmp_path / "cat")
    rocks = [{"diameter_m": 0.1 + 0.05 * i, "range_m": 3.0, "pixel_scale_m": 3.0 / NAVCAM_FOCAL_PX, "quality": OK}
             for i in range(12)]
    rocks.append({"diameter_m": 0.000177, "range_m": 1.8, "pixel_scale_m": 1.8 / NAVCAM_FOCAL_PX,
                  "quality": "footprint_too_thin,size_vs_footprint"})
    with cat.writer("r1") as w:
        w.commit(scene_row("A", imaged_area_m2=40.0, area_by_range_m2=[10.0] * 4), rocks_table("A", "r1", rocks), PART)
    sfd = from_catalog(cat.path, dedupe=False)
    assert sfd.flagged == 1 and sfd.diameters_m.size == 12
    assert sfd.diameters_m.min() == pytest.approx(0.1)  # the axis no longer runs down to 2e-4 m
    every = from_catalog(cat.path, dedupe=False, all_rocks=True)
    assert every.flagged == 0 and every.diameters_m.size == 13
    # completeness: 10 px at 4 m (95 % of the ground lies within the 4th 1-m band)
    assert sfd.completeness_m == pytest.approx(10 * 4.0 / NAVCAM_FOCAL_PX)
    assert sfd.d_min == pytest.approx(0.1)  # the fit never starts under 0.1 m
