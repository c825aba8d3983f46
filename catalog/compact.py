"""``rockcat compact``: merge small per-scene files without losing or duplicating a row.

Per rocks partition, the live rows of its part and compact files (those of each
scene's live run) are written to one new compact file whose metadata lists the files
it replaces; then those files are deleted. Readers skip files a compact file lists,
so a crash between the two steps shows each row once. The scenes table is compacted
the same way (newest record per scene): by ``compact`` and at the end of every run
(:func:`compact_scenes`). Runs under the catalogue lock.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from rockcat.catalog.schema import ROCKS_FILE_SCHEMA, SCENES_SCHEMA
from rockcat.catalog.store import REPLACES_KEY, Catalog, _write_atomic


def compact(path: str | Path) -> dict[str, int]:
    """Compact the catalogue at ``path``; return counts of files before/after and rows."""
    cat = Catalog(Path(path))
    stats = {"files_before": 0, "files_after": 0, "rocks": 0, "scenes": 0}
    with cat.writer("compact-" + uuid.uuid4().hex[:6]):
        scenes = cat.scenes()
        live = {(s, r) for s, r in zip(scenes.column("scene_id").to_pylist(), scenes.column("run_id").to_pylist())}
        files = cat.files("rocks")
        stats["files_before"] = len(files) + len(cat.files("scenes"))
        by_dir: dict[Path, list[Path]] = {}
        for f in files:
            by_dir.setdefault(f.parent, []).append(f)
        for folder, group in sorted(by_dir.items()):
            tables = []
            for f in group:
                t = pq.read_table(f, schema=ROCKS_FILE_SCHEMA)
                keys = list(zip(t.column("scene_id").to_pylist(), t.column("run_id").to_pylist()))
                mask = pa.array([k in live for k in keys])
                tables.append(t.filter(mask))
            merged = pa.concat_tables(tables) if tables else ROCKS_FILE_SCHEMA.empty_table()
            merged = merged.sort_by([("scene_id", "ascending"), ("rock_id", "ascending")])
            dest = folder / f"compact-{uuid.uuid4().hex}.parquet"
            rel = [str(f.relative_to(cat.path)) for f in group]
            _write_atomic(merged, dest, {REPLACES_KEY: json.dumps(rel).encode()})
            for f in group:
                f.unlink()
            stats["rocks"] += merged.num_rows
            stats["files_after"] += 1
        merged = compact_scenes(cat)
        stats["scenes"] = scenes.num_rows
        stats["files_after"] += 1 if merged else 0
    return stats


def compact_scenes(cat: Catalog) -> int:
    """Merge the live ``scenes`` files into one (newest record per scene); return how
    many files were merged (0 when there were fewer than two). The caller holds the
    catalogue lock; every run does this at its end, so a run reads one scenes file."""
    scene_files = cat.files("scenes")
    if len(scene_files) < 2:
        return 0
    scenes = cat.scenes()
    dest = cat.scenes_dir / f"compact-{uuid.uuid4().hex}.parquet"
    rel = [str(f.relative_to(cat.path)) for f in scene_files]
    _write_atomic(scenes.cast(SCENES_SCHEMA), dest, {REPLACES_KEY: json.dumps(rel).encode()})
    for f in scene_files:
        f.unlink()
    return len(scene_files)
