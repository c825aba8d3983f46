"""A catalogue written under an older schema (a column missing from its files) still
reads with today's columns: the missing column is null, typed, everywhere."""

import pyarrow as pa
import pyarrow.parquet as pq

import rockcat.catalog as rc
from catalog_rows import rocks_table, scene_row
from rockcat.catalog.compact import compact
from rockcat.catalog.query import query
from rockcat.catalog.store import Catalog

PART = {"source_kind": "tof", "mission": "bench-3"}


def _drop_from_files(files, column):
    for f in files:
        t = pq.read_table(f)
        pq.write_table(t.drop_columns([column]).replace_schema_metadata(t.schema.metadata), f)


def test_older_parts_read_with_todays_columns(tmp_path):
    c = Catalog(tmp_path / "cat")
    with c.writer("r1") as w:
        w.commit(scene_row("old", "r1", source_kind="tof", imaged_area_m2=None),
                 rocks_table("old", "r1", [{"score": 1.5}, {"score": 2.5}]), PART)
    # as if written before feature_size_m (rocks) and seconds (scenes) existed
    _drop_from_files(c.files("rocks"), "feature_size_m")
    _drop_from_files(c.files("scenes"), "seconds")
    assert "feature_size_m" not in pq.read_schema(c.files("rocks")[0]).names
    only_old = query(c.path, "SELECT feature_size_m, score FROM rocks ORDER BY score")
    assert only_old.schema.field("feature_size_m").type == pa.float64()
    assert only_old.column("feature_size_m").to_pylist() == [None, None]
    assert query(c.path, "SELECT seconds FROM scenes").column(0).to_pylist() == [None]
    with c.writer("r2") as w:
        w.commit(scene_row("new", "r2", source_kind="tof", seconds=1.0),
                 rocks_table("new", "r2", [{"score": 3.5, "feature_size_m": 0.5}]), PART)
    mixed = query(c.path, "SELECT feature_size_m FROM rocks ORDER BY score").column(0).to_pylist()
    assert mixed == [None, None, 0.5]
    rocks = rc.open(c.path).rocks()
    assert list(rocks.columns) == [f.name for f in rc.ROCKS_SCHEMA]
    compact(c.path)
    assert query(c.path, "SELECT feature_size_m FROM rocks ORDER BY score").column(0).to_pylist() == mixed
