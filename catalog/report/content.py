"""What the report reads from a catalogue: the scene list, the run history, and the
records and rocks of the scenes whose pages are (re)written. Everything goes through
the catalogue's read-only DuckDB connection (``rockcat.catalog.query.connect``)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa

from rockcat.catalog.query import connect
from rockcat.catalog.store import Catalog

#: the scenes' columns the list, the overview and the digests need (no scene_json)
LIST_COLUMNS = ("scene_id", "source_kind", "source", "mission", "sol", "site", "drive", "instrument", "product_id",
                "status", "error_type", "error_stage", "error", "failure_kind", "n_rocks", "imaged_area_m2",
                "run_id", "processed_at", "pipeline_hash", "input_hash", "acquired_at", "seconds", "image_only")
#: the scene page's record
DETAIL_COLUMNS = ("scene_id", "scene_json", "root", "source_paths", "pipeline", "timings", "notes")
#: the rocks' columns of a scene page's table, in order
TABLE_COLUMNS = ("rock_id", "method", "range_m", "width_m", "height_m", "diameter_m", "relief_m", "length_m",
                 "volume_m3", "angularity", "circularity", "area_px", "at_image_border", "quality")


@dataclass(frozen=True)
class Run:
    """One run in the catalogue's history: when it wrote, what, with which pipelines."""

    run_id: str
    started: Any  # first record written (UTC datetime)
    finished: Any  # last record written
    scenes: int
    ok: int
    failed: int
    pipeline_hashes: tuple[str, ...]
    live: int  # of its records, those still the newest of their scene


def scene_list(catalog: Path) -> list[dict[str, Any]]:
    """Return every scene's newest record (``LIST_COLUMNS``), ordered by scene id."""
    con = connect(catalog)
    try:
        return con.table("scenes").project(", ".join(LIST_COLUMNS)).order("scene_id").to_arrow_table().to_pylist()
    finally:
        con.close()


def run_history(catalog: Path) -> list[Run]:
    """Return the runs that wrote scene records, newest first (superseded records
    included: a run whose scenes were all redone since still appears, with live 0)."""
    if not Catalog(catalog).files("scenes"):  # no scene written yet
        return []
    con = connect(catalog)
    try:
        rows = con.execute(
            "SELECT p.run_id, min(p.processed_at), max(p.processed_at), count(*), count(*) FILTER (p.status = 'ok'), "
            "count(*) FILTER (p.status = 'failed'), list(DISTINCT p.pipeline_hash ORDER BY p.pipeline_hash), "
            "count(s.scene_id) FROM _scene_parts p LEFT JOIN scenes s "
            "ON p.scene_id = s.scene_id AND p.run_id = s.run_id AND p.processed_at = s.processed_at "
            "GROUP BY p.run_id ORDER BY 2 DESC").fetchall()
    finally:
        con.close()
    return [Run(r[0], r[1], r[2], r[3], r[4], r[5], tuple(h for h in r[6] if h), r[7]) for r in rows]


def _selected(con, table: str, ids: list[str], columns: str) -> pa.Table:
    con.register("_wanted", pa.table({"scene_id": pa.array(ids, pa.string())}))
    try:
        return con.table(table).filter("scene_id IN (SELECT scene_id FROM _wanted)").project(columns).to_arrow_table()
    finally:
        con.unregister("_wanted")


def scene_pages(catalog: Path, ids: list[str]):
    """Return, for the scenes ``ids``, their records (``DETAIL_COLUMNS``) by scene id and
    their rocks (every column, ordered by rock id) as pandas DataFrames by scene id (a
    scene without rocks is absent), read over one connection."""
    if not ids:
        return {}, {}
    con = connect(catalog)
    try:
        details = _selected(con, "scenes", ids, ", ".join(DETAIL_COLUMNS)).to_pylist()
        rocks = _selected(con, "rocks", ids, "*").to_pandas()
    finally:
        con.close()
    by_scene = {} if rocks.empty else {
        sid: g.sort_values("rock_id").reset_index(drop=True) for sid, g in rocks.groupby("scene_id", sort=False)}
    return {r["scene_id"]: r for r in details}, by_scene


def digest(record: dict[str, Any], salt: str) -> str:
    """Return a short digest of a scene's record: it changes whenever the scene is
    processed again (run, time, status, rocks, hashes) or the report's ``salt`` does."""
    keys = ("run_id", "processed_at", "status", "n_rocks", "pipeline_hash", "input_hash", "error")
    text = "|".join([salt] + [str(record.get(k)) for k in keys])
    return hashlib.blake2b(text.encode("utf-8", "surrogateescape"), digest_size=8).hexdigest()
