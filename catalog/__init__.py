"""The rock catalogue: schema, crash-safe storage, queries, size-frequency analysis.

>>> import rockcat.catalog as rc
>>> cat = rc.open("my-catalogue")
>>> rocks = cat.rocks()                     # pandas DataFrame of live rows
>>> rel = cat.relation("SELECT * FROM rocks WHERE diameter_m > 0.8")   # DuckDB relation
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rockcat.catalog.schema import ROCKS_SCHEMA, SCENES_SCHEMA, SCHEMA_VERSION

__all__ = ["open", "CatalogReader", "ROCKS_SCHEMA", "SCENES_SCHEMA", "SCHEMA_VERSION"]


@dataclass
class CatalogReader:
    """Read access to a catalogue folder (see :func:`open`)."""

    path: Path

    def connection(self):
        """Return a DuckDB connection with ``rocks`` and ``scenes`` views that cannot open,
        read or write any file (``rockcat.catalog.query``)."""
        from rockcat.catalog.query import connect

        return connect(self.path)

    def relation(self, sql: str = "SELECT * FROM rocks"):
        """Return a DuckDB relation for a read-only query."""
        from rockcat.catalog.query import check_read_only

        check_read_only(sql)
        return self.connection().sql(sql)

    def sql(self, sql: str):
        """Return the result of a read-only query as a pandas DataFrame."""
        from rockcat.catalog.query import query

        return query(self.path, sql).to_pandas()

    def rocks(self, where: str | None = None):
        """Return the live rocks (pandas), optionally filtered by one SQL expression
        (parsed as an expression, never spliced into SQL)."""
        from rockcat.catalog.query import expression

        if where is None:
            return self.sql("SELECT * FROM rocks")
        cond = expression(where)
        con = self.connection()
        try:
            return con.table("rocks").filter(cond).to_arrow_table().to_pandas()
        finally:
            con.close()

    def scenes(self):
        """Return the newest record of every scene (pandas)."""
        return self.sql("SELECT * FROM scenes")


def open(path: str | Path) -> CatalogReader:  # noqa: A001 - mirrors io.open's role
    """Open a catalogue folder for reading."""
    return CatalogReader(Path(path))
