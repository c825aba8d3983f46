"""Hand-made catalogue rows for tests: a scene row and a rocks table in the catalogue's
own schemas, every field not given left null."""

from datetime import datetime, timezone

import pyarrow as pa

from rockcat.catalog.schema import ROCKS_FILE_SCHEMA, SCENES_SCHEMA


def scene_row(scene_id: str, run_id: str = "r1", **fields) -> dict:
    """Return a processed scene's row (``status`` ok, source_kind rover unless given)."""
    row = {f.name: None for f in SCENES_SCHEMA}
    row.update(scene_id=scene_id, source_kind="rover", status="ok", run_id=run_id,
               processed_at=datetime.now(timezone.utc), input_hash="h", pipeline_hash="p")
    row.update(fields)
    return row


def rocks_table(scene_id: str, run_id: str, rows: list[dict], **common) -> pa.Table:
    """Return the rocks of one scene: ``rows`` (one dict of fields per rock, ids
    ``<scene>:0000``, ...) with ``common`` fields set on every rock."""
    cols = {f.name: [{**r, **common}.get(f.name) for r in rows] for f in ROCKS_FILE_SCHEMA}
    cols["rock_id"] = [f"{scene_id}:{i:04d}" for i in range(len(rows))]
    cols["scene_id"] = [scene_id] * len(rows)
    cols["run_id"] = [run_id] * len(rows)
    return pa.Table.from_pydict(cols, schema=ROCKS_FILE_SCHEMA)


#: the partition of the rows above
PART = {"source_kind": "rover", "mission": "MER2"}


def numbered_rocks(scene_id: str, run_id: str, n: int) -> pa.Table:
    """Return ``n`` rocks of one scene, diameters 0.1, 0.2, ... m."""
    return rocks_table(scene_id, run_id, [{"diameter_m": 0.1 * (i + 1)} for i in range(n)])


def ok_scene_row(scene_id: str, run_id: str, n: int, status: str = "ok") -> dict:
    """Return a scene row with ``n`` rocks and ``status``."""
    return scene_row(scene_id, run_id, status=status, n_rocks=n)
