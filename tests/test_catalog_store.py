"""Catalogue storage: atomic per-scene commits, replacement, the run lock."""

import os

import pytest

from catalog_rows import PART
from catalog_rows import numbered_rocks as _rocks
from catalog_rows import ok_scene_row as _scene_row
from rockcat.catalog.store import Catalog
from rockcat.catalog.query import query
from rockcat.errors import CatalogLockedError


def test_commit_then_replace(tmp_path):
    cat = Catalog(tmp_path / "c")
    with cat.writer("r1") as w:
        w.commit(_scene_row("A", "r1", 3), _rocks("A", "r1", 3), PART)
        w.commit(_scene_row("B", "r1", 2), _rocks("B", "r1", 2), PART)
    assert query(cat.path, "SELECT count(*) FROM rocks").column(0)[0].as_py() == 5
    with cat.writer("r2") as w:
        w.commit(_scene_row("A", "r2", 1), _rocks("A", "r2", 1), PART)
    t = query(cat.path, "SELECT scene_id, count(*) n FROM rocks GROUP BY 1 ORDER BY 1").to_pylist()
    assert t == [{"scene_id": "A", "n": 1}, {"scene_id": "B", "n": 2}]
    parts = sorted(p.name for p in (cat.path / "rocks").rglob("*.parquet"))
    assert len(parts) == 2  # the old part of A is gone
    assert all(p.parent.name == "mission=MER2" for p in (cat.path / "rocks").rglob("*.parquet"))


def test_failed_scene_keeps_catalogued_rows(tmp_path):
    cat = Catalog(tmp_path / "c")
    with cat.writer("r1") as w:
        w.commit(_scene_row("A", "r1", 3), _rocks("A", "r1", 3), PART)
    with cat.writer("r2") as w:
        w.commit(_scene_row("A", "r1", 0, status="failed"), None, PART)  # live rows stay r1
    assert query(cat.path, "SELECT count(*) FROM rocks").column(0)[0].as_py() == 3
    assert query(cat.path, "SELECT status FROM scenes").column(0)[0].as_py() == "failed"


def test_crash_between_rocks_and_commit_shows_old_rows(tmp_path):
    cat = Catalog(tmp_path / "c")
    with cat.writer("r1") as w:
        w.commit(_scene_row("A", "r1", 3), _rocks("A", "r1", 3), PART)
    # a crashed writer left a new rocks part (run r2) but no scenes record for it,
    # and a temporary file
    import pyarrow.parquet as pq

    d = cat.path / "rocks" / "source_kind=rover" / "mission=MER2"
    pq.write_table(_rocks("A", "r2", 7), d / "part-A~deadbeef-r2.parquet")
    (d / ".part-x.parquet.1234.tmp").write_bytes(b"partial")
    assert query(cat.path, "SELECT count(*) FROM rocks").column(0)[0].as_py() == 3
    assert query(cat.path, "SELECT DISTINCT run_id FROM rocks").column(0)[0].as_py() == "r1"


def test_second_writer_is_refused_naming_the_holder(tmp_path):
    cat = Catalog(tmp_path / "c")
    with cat.writer("run-one"):
        with pytest.raises(CatalogLockedError, match=rf"pid={os.getpid()} run=run-one"):
            with Catalog(tmp_path / "c").writer("run-two"):
                pass
    with cat.writer("run-three"):  # released afterwards
        pass


def test_pandas_reads_the_folder_with_partitions(tmp_path):
    import pandas as pd

    cat = Catalog(tmp_path / "c")
    with cat.writer("r1") as w:
        w.commit(_scene_row("A", "r1", 3), _rocks("A", "r1", 3), PART)
    df = pd.read_parquet(cat.path / "rocks")
    assert len(df) == 3 and set(df["mission"].astype(str)) == {"MER2"}
