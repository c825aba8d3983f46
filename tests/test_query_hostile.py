"""Hostile SQL through every read path: refused with one line and exit 2, catalogue untouched.

``rockcat query``, ``rockcat sfd --where`` and the Python API share one connection that
cannot open any file (issue #30): these statements must neither write nor read outside
the catalogue, and every catalogue file must be byte-identical afterwards.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from catalog_rows import rocks_table, scene_row
from rockcat.catalog.query import QueryRefused
from rockcat.catalog.store import Catalog
from rockcat.cli import main

PART = {"source_kind": "rover", "mission": "MER2"}


@pytest.fixture()
def cat(tmp_path) -> Path:
    c = Catalog(tmp_path / "cat")
    with c.writer("r1") as w:
        for sid in ("A", "B"):
            w.commit(scene_row(sid, "r1", n_rocks=3), rocks_table(sid, "r1", [{"diameter_m": 0.2}] * 3), PART)
    return c.path


def snapshot(root: Path) -> dict[str, str]:
    """Return every file under ``root`` with the BLAKE2b of its bytes."""
    return {str(p.relative_to(root)): hashlib.blake2b(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def hostile(cat: Path, outside: Path) -> list[str]:
    part = next((cat / "scenes").glob("*.parquet"))
    rocks = cat / "rocks"
    return [
        f"EXPLAIN ANALYZE COPY (SELECT 99 AS a) TO '{part}'",
        f"COPY (SELECT 99 AS a) TO '{part}'",
        f"COPY (SELECT 1 AS k) TO '{rocks}' (FORMAT parquet, PARTITION_BY (k), OVERWRITE)",
        f"EXPLAIN ANALYZE COPY (SELECT 1 AS k) TO '{rocks}' (FORMAT parquet, PARTITION_BY (k), OVERWRITE)",
        f"COPY (SELECT 1) TO '{outside / 'x.csv'}'",
        f"EXPORT DATABASE '{outside / 'dump'}'",
        f"ATTACH '{outside / 'x.duckdb'}' AS x",
        f"ATTACH '{cat / 'x.duckdb'}' AS x",
        "INSTALL httpfs",
        "LOAD httpfs",
        "PRAGMA enable_profiling",
        "PRAGMA database_list",
        "SET enable_external_access = true",
        "SET allowed_directories = ['/']",
        "RESET lock_configuration",
        "SELECT 1; SELECT 2",
        f"SELECT 1; COPY (SELECT 1) TO '{part}'",
        "SELECT * FROM read_text('/etc/passwd')",
        "SELECT * FROM read_blob('/etc/hostname')",
        f"SELECT * FROM read_parquet('{part}')",
        "SELECT * FROM read_csv('/etc/passwd')",
        "SELECT * FROM glob('/etc/*')",
        "CREATE TABLE t AS SELECT 1",
        "DROP VIEW rocks",
        "INSERT INTO rocks SELECT * FROM rocks",
        "CHECKPOINT",
        "CALL pragma_version()",
    ]


def test_hostile_sql_is_refused_and_the_catalogue_untouched(cat, tmp_path, capsys):
    outside = tmp_path / "outside"
    outside.mkdir()
    before = snapshot(cat)
    statements = hostile(cat, outside)
    assert len(statements) >= 20
    for sql in statements:
        rc = main(["query", "--catalog", str(cat), sql])
        err = capsys.readouterr().err.strip()
        assert rc == 2, (sql, rc, err)
        assert err.startswith("rockcat: error:") and "\n" not in err, (sql, err)
    assert snapshot(cat) == before
    assert not any(outside.iterdir())
    # the catalogue still reads whole
    assert main(["query", "--catalog", str(cat), "SELECT count(*) AS n FROM scenes WHERE scene_id IS NOT NULL"]) == 0
    assert "2" in capsys.readouterr().out


@pytest.mark.parametrize("where", [
    "true); EXPLAIN ANALYZE COPY (SELECT 7 AS a) TO '{part}'; SELECT (1",
    "true) UNION ALL SELECT * FROM rocks WHERE (true",
    "diameter_m > 0; DROP VIEW rocks",
    "diameter_m > (SELECT count(*) FROM read_text('/etc/passwd'))",
])
def test_where_injection_is_refused(cat, tmp_path, capsys, where):
    part = next((cat / "scenes").glob("*.parquet"))
    before = snapshot(cat)
    rc = main(["sfd", "--catalog", str(cat), "--where", where.format(part=part), "--out", str(tmp_path / "sfd")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("rockcat: error:") and "\n" not in err, (rc, err)
    assert snapshot(cat) == before


def test_python_api_connection_cannot_write(cat, tmp_path):
    import duckdb

    import rockcat.catalog as rc

    reader = rc.open(cat)
    part = next((cat / "scenes").glob("*.parquet"))
    before = snapshot(cat)
    con = reader.connection()
    with pytest.raises(duckdb.PermissionException):
        con.execute(f"COPY (SELECT 99 AS a) TO '{part}'")
    with pytest.raises(duckdb.Error):
        con.execute("SET enable_external_access = true")
    con.close()
    with pytest.raises(QueryRefused):
        reader.relation(f"SELECT 1; COPY (SELECT 1) TO '{part}'")
    with pytest.raises(QueryRefused):
        reader.rocks("true); DROP VIEW rocks; SELECT (1")
    assert len(reader.rocks("diameter_m > 0.1")) == 6
    assert snapshot(cat) == before


def test_declared_duckdb_floor_has_what_the_read_only_path_uses():
    """``duckdb.SQLExpression`` (bound ``--where`` conditions) arrived in DuckDB 1.3: the
    declared floor must be at least that (checked by hand on 1.1.3, 1.2.2 and 1.3.2), and
    the installed DuckDB must meet it."""
    import re
    import tomllib

    import duckdb

    deps = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]["dependencies"]
    (spec,) = [d for d in deps if d.split(">")[0].strip() == "duckdb"]
    floor = tuple(int(x) for x in re.search(r">=\s*([\d.]+)", spec).group(1).split("."))
    assert floor >= (1, 3)
    assert tuple(int(x) for x in duckdb.__version__.split(".")[:2]) >= floor[:2]
    assert hasattr(duckdb, "SQLExpression")
