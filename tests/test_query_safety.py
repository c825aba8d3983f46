"""Queries are read-only and confined to the catalogue."""

import pytest

from rockcat.catalog.query import QueryRefused, query
from catalog_rows import PART
from catalog_rows import numbered_rocks as _rocks
from catalog_rows import ok_scene_row as _scene_row

from rockcat.catalog.store import Catalog


@pytest.fixture()
def cat(tmp_path):
    c = Catalog(tmp_path / "c")
    with c.writer("r1") as w:
        w.commit(_scene_row("A", "r1", 3), _rocks("A", "r1", 3), PART)
    return c.path


@pytest.mark.parametrize("sql", [
    "CREATE TABLE t AS SELECT 1",
    "COPY (SELECT * FROM rocks) TO 'x.csv'",
    "INSERT INTO rocks VALUES (1)",
    "SELECT 1; DROP VIEW rocks",
    "ATTACH 'other.db'",
    "SET enable_external_access = true",
])
def test_writes_are_refused(cat, sql):
    with pytest.raises(QueryRefused, match="refused|only read"):
        query(cat, sql)


def test_reading_outside_the_catalogue_is_refused(cat):
    with pytest.raises(QueryRefused, match="outside the catalogue"):
        query(cat, "SELECT * FROM read_csv('/etc/passwd')")


def test_reads_work(cat):
    assert query(cat, "SELECT max(diameter_m) AS d FROM rocks").column(0)[0].as_py() == pytest.approx(0.3)
