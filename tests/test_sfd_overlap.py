"""Size-frequency analysis counts a rock seen in several scenes of one site once, and
overlapping ground once."""

import re

import numpy as np
import pandas as pd
import pytest

from rockcat.catalog.coverage import cell_keys, cell_runs, run_cells, union_cells
from rockcat.catalog.query import query
from rockcat.catalog.sfd import from_catalog
from rockcat.catalog.unique import duplicate_of, union_area
from rockcat.workflows.flow import reprocess
from prefect_server import SERVER

pytestmark = SERVER


def _rock(rid, scene, x, y, d, rng, site=5, frame="SITE_FRAME", mission="MER2"):
    return {"rock_id": rid, "scene_id": scene, "mission": mission, "site": site, "site_frame": frame,
            "site_x_m": x, "site_y_m": y, "diameter_m": d, "range_m": rng}


def test_the_same_rock_from_another_scene_is_a_duplicate_of_the_nearest_view():
    rocks = pd.DataFrame([
        _rock("a:0", "a", 0.0, 0.0, 0.40, 9.0),
        _rock("b:0", "b", 0.12, 0.05, 0.45, 4.0),   # the same rock, seen nearer from b
        _rock("b:1", "b", 1.00, 0.00, 0.30, 4.5),   # a neighbour 1 m away
        _rock("b:2", "b", -0.2, 0.05, 0.42, 4.2),   # b's second piece near a:0: only the nearest is a's
        _rock("c:0", "c", 0.0, 0.0, 0.40, 6.0, site=6),  # another site's frame
        _rock("d:0", "d", 0.05, 0.0, 1.30, 6.0),    # at the same place but three times the size
        _rock("a:1", "a", 1.05, 0.02, 0.30, 9.5),   # b:1 again
        _rock("e:0", "e", np.nan, np.nan, 0.4, 3.0, frame=None),  # no site coordinates
        # TOF captures of one pile on two days: no site index, the pile was dug in between
        _rock("f:0", "f", 0.0, 0.0, 0.50, 2.0, site=None, frame="WORLD_FRAME", mission="bench-1"),
        _rock("g:0", "g", 0.0, 0.0, 0.50, 2.1, site=None, frame="WORLD_FRAME", mission="bench-1"),
    ])
    dup = duplicate_of(rocks)
    assert dup.tolist() == ["b:0", None, None, None, None, None, "b:1", None, None, None]
    # within one scene close rocks stay distinct
    same = pd.DataFrame([_rock("a:0", "a", 0, 0, 0.4, 5), _rock("a:1", "a", 0.1, 0, 0.4, 5)])
    assert duplicate_of(same).isna().all()


def test_a_kept_rock_is_never_claimed_later():
    # a:0 is nearest its camera: it keeps itself and claims b's nearest piece b:0; b:1,
    # taken after it, must not claim a:0 back (that would drop a rock from the count)
    rocks = pd.DataFrame([
        _rock("a:0", "a", 0.0, 0.0, 0.40, 1.0),
        _rock("b:0", "b", 0.05, 0.0, 0.40, 5.0),
        _rock("b:1", "b", 0.12, 0.0, 0.40, 2.0),
    ])
    assert duplicate_of(rocks).tolist() == [None, "a:0", None]


def _cover(lo, hi):
    """Coverage runs of the 0.25 m cells lo..hi-1 along x at y = 0."""
    keys = cell_keys(np.column_stack([np.arange(lo, hi) * 0.25 + 0.1, np.zeros(hi - lo)]), 0.25)
    starts, lengths = cell_runs(keys)
    return {"coverage_cell_m": 0.25, "coverage_starts": starts, "coverage_lengths": lengths}


def test_union_area_counts_shared_cells_once():
    site = {"mission": "MER2", "site": 5, "site_frame": "SITE_FRAME"}
    scenes = pd.DataFrame([
        {**site, "imaged_area_m2": 100.0, **_cover(0, 1000)},
        {**site, "imaged_area_m2": 100.0, **_cover(500, 1500)},
        {**site, "site": 6, "imaged_area_m2": 80.0, **_cover(0, 1000)},   # another site: no overlap
        {**site, "imaged_area_m2": 30.0, "coverage_cell_m": None, "coverage_starts": None,
         "coverage_lengths": None},                                       # no coverage: as it is
    ])
    assert union_area(scenes) == pytest.approx(150.0 + 80.0 + 30.0)
    assert union_area(scenes.iloc[[0, 2, 3]]) == pytest.approx(210.0)


def test_coverage_runs_hold_every_cell_and_count_the_union():
    rng = np.random.default_rng(3)
    for _ in range(50):
        a = cell_keys(rng.uniform(-40, 40, (rng.integers(1, 300), 2)), 0.25)
        b = cell_keys(rng.uniform(-40, 40, (rng.integers(1, 300), 2)), 0.25)
        (sa, la), (sb, lb) = cell_runs(a), cell_runs(b)
        assert np.array_equal(run_cells(sa, la), a)
        assert union_cells(np.r_[sa, sb], np.r_[la, lb]) == np.union1d(a, b).size
    # keys order cells by x, then y; a frame's ground is far fewer runs than cells
    gx, gy = np.meshgrid(np.arange(-10, 10, 0.25), np.arange(2, 12, 0.25))
    keys = cell_keys(np.column_stack([gx.ravel(), gy.ravel()]) + 0.1, 0.25)
    assert np.array_equal(keys >> 32, np.repeat(np.arange(-40, 40), 40))
    assert cell_runs(keys)[0].size == 80 and keys.size == 3200


def _copy_as_new_product(archive):
    """Copy one scene's image and XYZ as a second product of the same pose (the rover
    imaged the same ground again): the spacecraft clock in names and labels + 1."""
    ffl = sorted(archive.rglob("*FFL*.IMG"))[0]
    sclk = re.match(r"2N(\d{9})", ffl.name).group(1)
    new = f"{int(sclk) + 1:09d}"
    for src in (ffl, ffl.with_name(ffl.name.replace("FFL", "XYL"))):
        dst = src.with_name(src.name.replace(sclk, new))
        dst.write_bytes(src.read_bytes().replace(sclk.encode(), new.encode()))
    return new


@pytest.mark.slow
def test_a_scene_imaged_twice_adds_no_rock_and_no_area(tmp_path, archive_copy):
    root = str(archive_copy / "archive")
    once = tmp_path / "once"
    reprocess(roots=[root], catalog=str(once), workers=0)
    sclk = _copy_as_new_product(archive_copy / "archive")
    twice = tmp_path / "twice"
    summary = reprocess(roots=[root], catalog=str(twice), workers=0)
    assert summary["ok"] == 4
    a, b = from_catalog(once), from_catalog(twice)
    plain = from_catalog(twice, dedupe=False)
    repeated = query(twice, "SELECT count(*) FROM rocks WHERE diameter_m IS NOT NULL").column(0)[0].as_py()
    assert plain.diameters_m.size == repeated > a.diameters_m.size
    assert b.diameters_m.size == a.diameters_m.size and b.duplicates == repeated - a.diameters_m.size
    assert np.allclose(b.diameters_m, a.diameters_m)
    copy_area = query(twice, f"SELECT imaged_area_m2 FROM scenes WHERE scene_id LIKE '%{sclk}%'").column(0)
    assert b.area_m2 == pytest.approx(a.area_m2)
    assert plain.area_m2 == pytest.approx(a.area_m2 + copy_area[0].as_py())  # the copy's ground twice
    # a scene-level condition selects the area's scenes too; a rock-level one cannot
    one_site = query(once, "SELECT min(site) FROM scenes").column(0)[0].as_py()
    sel = from_catalog(twice, where=f"site = {one_site}")
    assert sel.area_filtered and sel.area_m2 <= b.area_m2
    assert not from_catalog(twice, where="range_m < 10").area_filtered
