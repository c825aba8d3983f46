"""``rockcat compact``: merge small per-scene files without losing or duplicating a row.

Per rocks partition, the live rows of its part and compact files (those of each
scene's live run) are written to one new compact file whose metadata lists the files
it replaces; then those files are deleted. Readers skip files a compact file lists,
so a crash between the two steps shows each row once. The scenes table is compacted
the same way (newest record per scene): by ``compact`` and at the end of every run
(:func:`compact_scenes`). Every run also merges the per-scene rocks parts of a
partition once they are more than ``MAX_ROCK_PARTS`` (:func:`compact_rock_parts`).
Runs under the catalogue lock.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path

import pyarrow as pa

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
            stats["rocks"] += _merge(cat, folder, group, live)
            stats["files_after"] += 1
        merged = compact_scenes(cat)
        stats["scenes"] = scenes.num_rows
        stats["files_after"] += 1 if merged else 0
    return stats


#: a run that leaves more per-scene rocks parts than this in a partition merges them
MAX_ROCK_PARTS = 256


def compact_rock_parts(cat: Catalog, max_parts: int | None = None) -> int:
    """Merge the per-scene rocks parts of every partition holding more than ``max_parts``
    (default ``MAX_ROCK_PARTS``) of them into one compact file (their live rows; earlier compact files are left as
    they are, so a run's cost does not grow with the catalogue); return how many parts
    were merged. The caller holds the catalogue lock; every run does this at its end,
    so a query reads a few large files, not one per scene."""
    max_parts = MAX_ROCK_PARTS if max_parts is None else max_parts
    by_dir: dict[Path, list[Path]] = {}
    for f in cat.files("rocks"):
        if f.name.startswith("part-"):
            by_dir.setdefault(f.parent, []).append(f)
    crowded = {d: g for d, g in by_dir.items() if len(g) > max_parts}
    if not crowded:
        return 0
    scenes = cat.scenes()
    live = set(zip(scenes.column("scene_id").to_pylist(), scenes.column("run_id").to_pylist()))
    for folder, group in sorted(crowded.items()):
        _merge(cat, folder, group, live)
    return sum(len(g) for g in crowded.values())


def _merge(cat: Catalog, folder: Path, group: list[Path], live: set) -> int:
    """Write the live rows of the rocks files ``group`` (one partition ``folder``) to one
    compact file listing them as replaced, then delete them; return the rows kept."""
    import pyarrow.dataset as pads

    t = pads.dataset([str(f) for f in group], schema=ROCKS_FILE_SCHEMA, format="parquet").to_table()
    keys = zip(t.column("scene_id").to_pylist(), t.column("run_id").to_pylist())
    merged = t.filter(pa.array([k in live for k in keys], pa.bool_()))
    merged = merged.sort_by([("scene_id", "ascending"), ("rock_id", "ascending")])
    dest = folder / f"compact-{uuid.uuid4().hex}.parquet"
    rel = [str(f.relative_to(cat.path)) for f in group]
    _write_atomic(merged, dest, {REPLACES_KEY: json.dumps(rel).encode()})
    for f in group:
        f.unlink()
    return merged.num_rows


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
