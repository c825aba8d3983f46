"""Read-only SQL over a catalogue with DuckDB: views ``rocks`` and ``scenes``.

``scenes`` holds the newest record per scene; ``rocks`` only the rows of each scene's
live run (see ``rockcat.catalog.store``), so superseded or half-committed parts are
never visible.

Every connection that runs user SQL (``rockcat query``, ``rockcat sfd --where``, the
Python API) is one that cannot write anywhere, by DuckDB's own settings rather than by
reading the SQL: the Parquet parts reach DuckDB as Arrow datasets (pyarrow reads the
files), and DuckDB itself runs with ``enable_external_access = false`` and no allowed
directories (no file it can open: no COPY, EXPORT, ATTACH, INSTALL, ``read_text`` or
``read_parquet`` of anything) and ``lock_configuration = true`` (no SET). On top of
that a call takes one statement, and only SELECT or EXPLAIN. Conditions (``--where``)
are parsed as one SQL expression and applied through DuckDB's relation API, never
spliced into SQL text.
"""

from __future__ import annotations

from pathlib import Path

import duckdb
import pyarrow as pa

from rockcat.catalog.schema import PARTITION_COLUMNS, ROCKS_SCHEMA, SCENES_SCHEMA
from rockcat.catalog.store import Catalog
from rockcat.errors import RockcatError

READ_STATEMENTS = {duckdb.StatementType.SELECT, duckdb.StatementType.EXPLAIN}


class QueryRefused(RockcatError):
    """A statement that would write or leave the catalogue."""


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


def _dataset(files: list[Path], schema: pa.Schema, base: Path, hive: bool):
    """Return a pyarrow dataset over ``files`` read with ``schema`` (columns a file lacks,
    from an older schema version, read as nulls; hive partition columns from the path)."""
    import pyarrow.dataset as ds

    part = ds.partitioning(pa.schema([schema.field(c) for c in PARTITION_COLUMNS]), flavor="hive") if hive else None
    return ds.dataset([str(f) for f in files], schema=schema, format="parquet", partitioning=part,
                      partition_base_dir=str(base) if hive else None)


def connect(path: str | Path) -> duckdb.DuckDBPyConnection:
    """Return an in-memory DuckDB connection with ``rocks`` and ``scenes`` views that
    cannot open any file (see the module docstring)."""
    cat = Catalog(Path(path))
    if not cat.path.is_dir():
        raise RockcatError(f"{cat.path}: no catalogue here (run `rockcat run ... --catalog {cat.path}` first)")
    con = duckdb.connect(":memory:", config={"enable_external_access": False, "autoinstall_known_extensions": False,
                                             "autoload_known_extensions": False})
    scene_files = cat.files("scenes")
    rock_files = cat.files("rocks")
    if scene_files:
        con.register("_scene_parts", _dataset(scene_files, SCENES_SCHEMA, cat.scenes_dir, hive=False))
        con.execute("CREATE VIEW scenes AS SELECT * FROM _scene_parts "
                    "QUALIFY row_number() OVER (PARTITION BY scene_id ORDER BY processed_at DESC) = 1")
    else:
        _empty_view(con, "scenes", SCENES_SCHEMA)
    if rock_files:
        con.register("_rock_parts", _dataset(rock_files, ROCKS_SCHEMA, cat.rocks_dir, hive=True))
        cols = ", ".join(f'r."{f.name}"' for f in ROCKS_SCHEMA)
        con.execute(f"CREATE VIEW rocks AS SELECT {cols} FROM _rock_parts r "
                    "SEMI JOIN scenes s ON r.scene_id = s.scene_id AND r.run_id = s.run_id")
    else:
        _empty_view(con, "rocks", ROCKS_SCHEMA)
    con.execute("SET lock_configuration = true")
    return con


def check_read_only(sql: str) -> None:
    """Raise :class:`QueryRefused` unless ``sql`` is one SELECT or EXPLAIN statement."""
    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as e:
        raise QueryRefused(f"cannot parse query: {' '.join(str(e).split())}") from None
    if not statements:
        raise QueryRefused("empty query")
    if len(statements) > 1:
        raise QueryRefused(f"refused: one statement per query, got {len(statements)}")
    if statements[0].type not in READ_STATEMENTS:
        raise QueryRefused(f"refused: only read queries are allowed, got a {statements[0].type.name} statement")


def expression(condition: str) -> "duckdb.Expression":
    """Return ``condition`` parsed as one SQL expression; raise :class:`QueryRefused` when
    it is not exactly one (``"x > 1); DROP ..."`` is not)."""
    try:
        return duckdb.SQLExpression(condition)
    except duckdb.Error as e:
        raise QueryRefused(f"refused: the condition {condition!r} is not one SQL expression "
                           f"({' '.join(str(e).split())})") from None


def _refusal(e: duckdb.Error) -> RockcatError:
    """Return the one-line error for a DuckDB error raised by user SQL."""
    msg = " ".join(str(e).split())
    if isinstance(e, duckdb.PermissionException):
        return QueryRefused(f"refused: the query reaches outside the catalogue ({msg})")
    if isinstance(e, duckdb.InvalidInputException) and "configuration" in msg:
        return QueryRefused(f"refused: settings are locked ({msg})")
    return RockcatError(f"query failed: {msg}")


def query(path: str | Path, sql: str) -> pa.Table:
    """Run one read-only statement on the catalogue; return an Arrow table."""
    check_read_only(sql)
    con = connect(path)
    try:
        return con.sql(sql).to_arrow_table()
    except duckdb.Error as e:
        raise _refusal(e) from None
    finally:
        con.close()
