"""Hand-made catalogues give known answers: the paper's queries, per-sol counts,
size-frequency from a catalogue, and compaction that keeps every row once."""

import pytest

import rockcat.catalog as rc
from catalog_rows import rocks_table, scene_row
from rockcat.catalog.compact import compact
from rockcat.catalog.query import query
from rockcat.catalog.sfd import from_catalog
from rockcat.catalog.store import Catalog


def _scene(scene_id, run_id, sol, area):
    return scene_row(scene_id, run_id, sol=sol, imaged_area_m2=area)


def _rocks(scene_id, run_id, sol, rows):
    return rocks_table(scene_id, run_id, rows, sol=sol)


@pytest.fixture()
def cat(tmp_path):
    c = Catalog(tmp_path / "cat")
    part = {"source_kind": "rover", "mission": "MER2"}
    with c.writer("r1") as w:
        w.commit(_scene("A", "r1", 1900, 10.0), _rocks("A", "r1", 1900, [
            {"diameter_m": 0.30, "width_m": 0.30, "circularity": 0.10, "angularity": 0.02},
            {"diameter_m": 0.90, "width_m": 0.90, "circularity": 0.60, "angularity": 0.09},
        ]), part)
        w.commit(_scene("B", "r1", 1902, 30.0), _rocks("B", "r1", 1902, [
            {"diameter_m": 0.15, "width_m": 0.15, "circularity": 0.05, "angularity": 0.20},
            {"diameter_m": 1.20, "width_m": 1.20, "circularity": 0.40, "angularity": 0.01},
            {"diameter_m": 0.50, "width_m": 0.50, "circularity": 0.30, "angularity": 0.05},
        ]), part)
    return c.path


def test_intelligent_queries(cat):
    one = lambda sql: query(cat, sql).to_pylist()[0]  # noqa: E731
    assert one("SELECT rock_id FROM rocks ORDER BY circularity LIMIT 1")["rock_id"] == "B:0000"
    assert one("SELECT rock_id FROM rocks ORDER BY angularity DESC LIMIT 1")["rock_id"] == "B:0000"
    assert one("SELECT rock_id FROM rocks ORDER BY width_m DESC LIMIT 1")["rock_id"] == "B:0001"
    per_sol = query(cat, "SELECT sol, count(*) n FROM rocks GROUP BY sol ORDER BY sol").to_pylist()
    assert per_sol == [{"sol": 1900, "n": 2}, {"sol": 1902, "n": 3}]
    big = query(cat, "SELECT rock_id FROM rocks WHERE diameter_m > 0.8 ORDER BY rock_id").column(0).to_pylist()
    assert big == ["A:0001", "B:0001"]


def test_python_api(cat):
    c = rc.open(cat)
    assert len(c.rocks()) == 5 and len(c.rocks("diameter_m > 0.8")) == 2
    assert set(c.scenes()["scene_id"]) == {"A", "B"}
    assert c.relation("SELECT count(*) FROM rocks").fetchall() == [(5,)]


def test_sfd_from_catalogue(cat):
    sfd = from_catalog(cat, d_min=0.1)
    assert sfd.area_m2 == 40.0
    assert sfd.cum_number_per_m2[-1] == pytest.approx(5 / 40)
    only_big = from_catalog(cat, where="diameter_m > 0.8")
    assert only_big.diameters_m.tolist() == [1.2, 0.9]


def test_sfd_counts_only_the_rocks_of_scenes_with_an_area(cat):
    with Catalog(cat).writer("r2") as w:  # a TOF frame: boulders with sizes, no imaged area
        w.commit(scene_row("T", "r2", source_kind="tof"), rocks_table("T", "r2", [{"diameter_m": 0.7}]),
                 {"source_kind": "tof", "mission": "bench-1"})
    sfd = from_catalog(cat, d_min=0.1)
    assert sfd.diameters_m.size == 5 and sfd.area_m2 == 40.0


def test_compact_keeps_every_live_row_once(cat, tmp_path):
    # reprocess A (new run) so the old rows of A are superseded, then compact
    c = Catalog(cat)
    with c.writer("r2") as w:
        w.commit(_scene("A", "r2", 1900, 10.0), _rocks("A", "r2", 1900, [{"diameter_m": 0.33}]),
                 {"source_kind": "rover", "mission": "MER2"})
    before = sorted(query(cat, "SELECT rock_id, run_id FROM rocks").to_pylist(), key=str)
    stats = compact(cat)
    after = sorted(query(cat, "SELECT rock_id, run_id FROM rocks").to_pylist(), key=str)
    assert before == after and len(after) == 4
    assert stats["files_after"] == 2
    assert len(list((cat / "rocks").rglob("*.parquet"))) == 1
    # a reprocessed scene after compaction still replaces its rows
    with c.writer("r3") as w:
        w.commit(_scene("B", "r3", 1902, 30.0), _rocks("B", "r3", 1902, [{"diameter_m": 2.0}]),
                 {"source_kind": "rover", "mission": "MER2"})
    assert query(cat, "SELECT count(*) FROM rocks").column(0)[0].as_py() == 2
