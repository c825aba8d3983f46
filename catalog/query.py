"""Read-only SQL over a catalogue with DuckDB: views ``rocks`` and ``scenes``.

``scenes`` holds the newest record per scene; ``rocks`` only the rows of each scene's
live run (see ``rockcat.catalog.store``), so superseded or half-committed parts are
never visible. Connections are sandboxed: DuckDB may read only the catalogue folder
(``allowed_directories`` with external access disabled and the configuration
locked), and only read statements (SELECT, WITH ..., EXPLAIN, DESCRIBE, SHOW,
PRAGMA-free) are accepted.
"""

from __future__ import annotations

from pathlib import Path

import duckdb
import pyarrow as pa

from rockcat.catalog.schema import ROCKS_SCHEMA, SCENES_SCHEMA
from rockcat.catalog.store import Catalog
from rockcat.errors import RockcatError

READ_STATEMENTS = {duckdb.StatementType.SELECT, duckdb.StatementType.EXPLAIN}


class QueryRefused(RockcatError):
    """A statement that would write or leave the catalogue."""


def _sql_list(paths: list[Path]) -> str:
    return "[" + ", ".join("'" + str(p).replace("'", "''") + "'" for p in paths) + "]"


def _columns(con: duckdb.DuckDBPyConnection, src: str, empty: str, prefix: str) -> str:
    """Return the select list of the current schema's columns over ``src``: a column the
    files do not hold (written under an older schema version, before it was added) is
    a typed NULL, so every catalogue reads with today's columns."""
    present = {row[0] for row in con.execute(f"DESCRIBE SELECT * FROM {src}").fetchall()}
    out = []
    for name, typ in con.execute(f"SELECT column_name, column_type FROM (DESCRIBE {empty})").fetchall():
        out.append(f'{prefix}"{name}"' if name in present else f'CAST(NULL AS {typ}) AS "{name}"')
    return ", ".join(out)


_DUCKDB_TYPES = {"bool": "BOOLEAN", "int8": "TINYINT", "int32": "INTEGER", "int64": "BIGINT", "float": "FLOAT",
                 "double": "DOUBLE", "string": "VARCHAR"}


def duckdb_type(t: pa.DataType) -> str:
    """Return the DuckDB type of an Arrow type of the catalogue schema, as DuckDB
    itself maps it when it scans Arrow data."""
    if pa.types.is_list(t):
        return duckdb_type(t.value_type) + "[]"
    if pa.types.is_map(t):
        return f"MAP({duckdb_type(t.key_type)}, {duckdb_type(t.item_type)})"
    if pa.types.is_timestamp(t):
        return "TIMESTAMP WITH TIME ZONE" if t.tz else "TIMESTAMP"
    return _DUCKDB_TYPES[str(t)]


def _empty_view(con: duckdb.DuckDBPyConnection, name: str, schema: pa.Schema) -> None:
    """Create view ``name``: no rows, the columns of ``schema``. Built in SQL, because
    handing DuckDB an Arrow table imports pandas (0.5-1 s of every command's start)."""
    cols = ", ".join(f'CAST(NULL AS {duckdb_type(f.type)}) AS "{f.name}"' for f in schema)
    con.execute(f"CREATE VIEW {name} AS SELECT {cols} WHERE false")


def connect(path: str | Path) -> duckdb.DuckDBPyConnection:
    """Return an in-memory DuckDB connection with ``rocks`` and ``scenes`` views,
    confined to reading the catalogue folder."""
    cat = Catalog(Path(path))
    if not cat.path.is_dir():
        raise RockcatError(f"{cat.path}: no catalogue here (run `rockcat run ... --catalog {cat.path}` first)")
    con = duckdb.connect(":memory:")
    root = str(cat.path.resolve())
    scene_files = cat.files("scenes")
    rock_files = cat.files("rocks")
    _empty_view(con, "_scenes_empty", SCENES_SCHEMA)
    _empty_view(con, "_rocks_empty", ROCKS_SCHEMA)
    if scene_files:
        src = f"read_parquet({_sql_list(scene_files)}, union_by_name=true)"
        cols = _columns(con, src, "_scenes_empty", "")
        con.execute(
            f"CREATE VIEW scenes AS SELECT {cols} FROM {src} "
            "QUALIFY row_number() OVER (PARTITION BY scene_id ORDER BY processed_at DESC) = 1"
        )
    else:
        con.execute("CREATE VIEW scenes AS SELECT * FROM _scenes_empty")
    if rock_files:
        src = (f"read_parquet({_sql_list(rock_files)}, hive_partitioning=true, "
               "hive_types={'source_kind': VARCHAR, 'mission': VARCHAR}, union_by_name=true)")
        cols = _columns(con, src, "_rocks_empty", "r.")
        con.execute(
            f"CREATE VIEW rocks AS SELECT {cols} FROM {src} r "
            "SEMI JOIN scenes s ON r.scene_id = s.scene_id AND r.run_id = s.run_id"
        )
    else:
        con.execute("CREATE VIEW rocks AS SELECT * FROM _rocks_empty")
    con.execute(f"SET allowed_directories = ['{root}']")
    con.execute("SET enable_external_access = false")
    con.execute("SET lock_configuration = true")
    return con


def check_read_only(sql: str) -> None:
    """Raise :class:`QueryRefused` unless every statement in ``sql`` only reads."""
    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as e:
        raise QueryRefused(f"cannot parse query: {e}") from None
    if not statements:
        raise QueryRefused("empty query")
    for st in statements:
        if st.type not in READ_STATEMENTS:
            raise QueryRefused(f"refused: only read queries are allowed, got a {st.type.name} statement")


def query(path: str | Path, sql: str) -> pa.Table:
    """Run a read-only query on the catalogue; return an Arrow table."""
    check_read_only(sql)
    con = connect(path)
    try:
        return con.sql(sql).to_arrow_table()
    except duckdb.PermissionException as e:
        raise QueryRefused(f"refused: the query reaches outside the catalogue ({e})") from None
    except duckdb.Error as e:
        raise RockcatError(f"query failed: {e}") from None
    finally:
        con.close()
