"""A size-frequency analysis within a range window (`rockcat sfd --max-range`): the
rocks and the imaged area are both limited to the window, overlapping frames still
count once, and the area of a scene is split by range from its camera."""

import json

import numpy as np
import pytest
import xarray as xr

from catalog_rows import rocks_table, scene_row
from rockcat.catalog.coverage import banded_cells, cell_runs, ground_coverage, run_bands
from rockcat.catalog.sfd import from_catalog
from rockcat.catalog.store import Catalog
from rockcat.cli import main
from rockcat.errors import RockcatError
from prefect_server import SERVER

pytestmark = SERVER

SITE = {"mission": "MER2", "site": 7, "site_frame": "SITE_FRAME"}
PART = {"source_kind": "rover", "mission": "MER2"}


def _frame(x0: float) -> dict:
    """A 10 x 5 m frame whose camera stands at x = x0 and looks along +x: a cell's range
    band is floor(x - x0); 5 m^2 of ground in each of the bands 0-9."""
    gx, gy = np.meshgrid(np.arange(x0, x0 + 10, 0.25) + 0.1, np.arange(0, 5, 0.25) + 0.1, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    keys, bands = banded_cells(xy, np.floor(xy[:, 0] - x0).astype(np.int8), 0.25)
    starts, lengths = cell_runs(keys, bands)
    return {"imaged_area_m2": 50.0, "area_by_range_m2": [5.0] * 10, "coverage_cell_m": 0.25,
            "coverage_starts": starts.tolist(), "coverage_lengths": lengths.tolist(),
            "coverage_bands": run_bands(keys, bands, starts).tolist()}


def _rock(x: float, d: float, x_camera: float) -> dict:
    return {"site_x_m": x, "site_y_m": 2.0, "diameter_m": d, "width_m": d, "range_m": x - x_camera}


@pytest.fixture
def catalog(tmp_path):
    cat = Catalog(tmp_path / "cat")
    with cat.writer("r1") as w:  # cameras at x = 0 and 5: the ground at 5-10 m is in both frames
        w.commit(scene_row("A", sol=10, **SITE, **_frame(0.0)),
                 rocks_table("A", "r1", [_rock(2.0, 0.3, 0.0), _rock(7.0, 0.4, 0.0)], sol=10, **SITE), PART)
        w.commit(scene_row("B", sol=11, **SITE, **_frame(5.0)),
                 rocks_table("B", "r1", [_rock(7.05, 0.42, 5.0), _rock(12.0, 0.2, 5.0)], sol=11, **SITE), PART)
    return cat.path


def test_the_window_limits_rocks_and_area_together(catalog):
    whole = from_catalog(catalog)
    assert (whole.diameters_m.size, whole.area_m2, whole.duplicates) == (3, 75.0, 1)
    near = from_catalog(catalog, max_range_m=5)
    # each camera's first 5 m: A's x 0-5 and B's x 5-10, which A sees only beyond 5 m
    assert near.area_m2 == pytest.approx(50.0) and near.summed_area_m2 == pytest.approx(50.0)
    assert sorted(near.diameters_m) == [0.3, 0.42] and near.duplicates == 0
    far = from_catalog(catalog, min_range_m=5, max_range_m=10)
    assert far.area_m2 == pytest.approx(50.0)
    assert sorted(far.diameters_m) == [0.2, 0.4]
    # the window that holds everything gives the unlimited figures
    full = from_catalog(catalog, max_range_m=10)
    assert (full.diameters_m.size, full.area_m2, full.duplicates) == (3, pytest.approx(75.0), 1)
    plain = from_catalog(catalog, dedupe=False, max_range_m=5)
    assert (plain.diameters_m.size, plain.area_m2) == (2, pytest.approx(50.0))


def test_a_window_that_is_not_whole_bands_is_refused(catalog):
    with pytest.raises(RockcatError, match="whole multiples of 1 m"):
        from_catalog(catalog, max_range_m=7.5)
    with pytest.raises(RockcatError, match="minimum under maximum"):
        from_catalog(catalog, min_range_m=10, max_range_m=5)


def test_scenes_without_area_by_range_are_left_out_and_reported(catalog, capsys):
    cat = Catalog(catalog)
    with cat.writer("r2") as w:  # as catalogued before schema 4: coverage without range bands
        old = {k: v for k, v in _frame(0.0).items() if k not in ("area_by_range_m2", "coverage_bands")}
        w.commit(scene_row("C", "r2", sol=12, **{**SITE, "site": 8}, **old),
                 rocks_table("C", "r2", [_rock(1.0, 0.5, 0.0)], sol=12, **{**SITE, "site": 8}), PART)
    assert from_catalog(catalog).diameters_m.size == 4  # counted as it is without a window
    near = from_catalog(catalog, max_range_m=5)
    assert near.no_range_bands == 1 and near.area_m2 == pytest.approx(50.0) and near.diameters_m.size == 2
    assert main(["sfd", "--catalog", str(catalog), "--out", str(catalog.parent / "sfd"), "--max-range", "5"]) == 0
    text = capsys.readouterr().out
    assert "2 rocks over 50.0 m^2" in text
    assert "range window 0-5 m" in text and "1 scenes left out" in text and "--force" in text
    assert main(["sfd", "--catalog", str(catalog), "--out", str(catalog.parent / "sfd"), "--max-range", "2.5"]) != 0


def test_a_scenes_area_is_split_by_range_from_its_camera():
    # flat ground 1.5 m under the camera, sampled every 2 cm over 24 x 24 m
    g = np.arange(-12.0, 12.0, 0.02) + 0.01
    gx, gy = np.meshgrid(g, g)
    xyz = np.stack([gx, gy, np.full_like(gx, 1.5)], axis=-1).astype(np.float32)
    state = xr.Dataset({"xyz": (("y", "x", "xyz"), xyz)},
                       attrs={"camera": json.dumps({"c": [0.0, 0.0, 0.0]}), "to_site": json.dumps(np.eye(4).tolist()),
                              "site_frame": "SITE_FRAME", "accepted_range_m": 30.0})  # as the merge stage says
    cov = ground_coverage(state)
    assert cov.area_by_range_m2.size == 30 and cov.area_by_range_m2.sum() == pytest.approx(cov.area_m2)
    for i in range(2, 11):  # band i: ground between the circles where range = i and i + 1
        r0, r1 = np.sqrt(max(i ** 2 - 1.5 ** 2, 0)), np.sqrt((i + 1) ** 2 - 1.5 ** 2)
        assert cov.area_by_range_m2[i] == pytest.approx(np.pi * (r1 ** 2 - r0 ** 2), rel=0.03)
    # a disc of radius r counts the cells its edge cuts too: about r * pi * cell more
    r = np.sqrt(4 - 2.25)
    assert cov.area_by_range_m2[:2].sum() == pytest.approx(np.pi * r * r + np.pi * r * 0.1, rel=0.03)
    assert cov.area_m2 == pytest.approx(24 * 24, rel=0.01)
    assert cov.area_by_range_m2[18:].sum() == 0  # the square's corners are 17.04 m away
    # the coverage cells carry the same bands: the cells within 5 m of the camera
    inside = cov.cells[cov.cell_bands < 5].size * 0.25 ** 2
    r = np.sqrt(25 - 2.25)
    assert inside == pytest.approx(np.pi * r * r + np.pi * r * 0.25, rel=0.02)
    # without a camera model, ranges are from the frame's origin, as the rocks' range_m are
    no_camera = xr.Dataset({"xyz": state["xyz"]}, attrs={k: v for k, v in state.attrs.items() if k != "camera"})
    bare = ground_coverage(no_camera)
    assert np.array_equal(bare.area_by_range_m2, cov.area_by_range_m2) and np.array_equal(bare.cell_bands, cov.cell_bands)


@pytest.mark.slow
def test_a_processed_archive_splits_its_area_by_range(tmp_path, archive_copy):
    from rockcat.catalog.query import query
    from rockcat.workflows.flow import reprocess

    cat = tmp_path / "cat"
    assert reprocess(roots=[str(archive_copy / "archive")], catalog=str(cat), workers=0)["ok"] == 3
    rows = query(cat, "SELECT imaged_area_m2, area_by_range_m2, coverage_lengths, coverage_bands FROM scenes").to_pylist()
    for r in rows:
        assert sum(r["area_by_range_m2"]) == pytest.approx(r["imaged_area_m2"])
        assert len(r["coverage_bands"]) == len(r["coverage_lengths"]) and max(r["coverage_bands"]) < 30
    whole, within = from_catalog(cat), from_catalog(cat, max_range_m=30)
    assert within.diameters_m.size == whole.diameters_m.size and within.area_m2 == pytest.approx(whole.area_m2)
    near = from_catalog(cat, max_range_m=10)
    n_near = query(cat, "SELECT count(*) FROM rocks WHERE diameter_m IS NOT NULL AND range_m < 10").column(0)[0].as_py()
    assert near.diameters_m.size == n_near < whole.diameters_m.size
    expected = sum(sum(r["area_by_range_m2"][:10]) for r in rows)  # one frame per site: nothing shared
    assert near.area_m2 == pytest.approx(expected) and 0 < near.area_m2 < whole.area_m2
