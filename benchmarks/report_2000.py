"""`rockcat report` on a 2,000-scene catalogue: the time to write the whole site (every
picture drawn for real on a local Dask cluster), the weight of its pages, and the
incremental re-runs; the peer is what it replaces, one `rockcat show` per scene.

    .venv/bin/python benchmarks/report_2000.py [--scenes 2000] [--workers 2] [--size 512] [--keep DIR]

The catalogue: a `rockcat synth` archive of 4 rover scenes and 4 TOF frames is
catalogued, then its records and rocks are written again under N distinct scene ids
(sols, sites and missions spread as an archive's are) with the real catalogue writer;
every copy points at its original's inputs, so each picture is really drawn from the
PDS products or the PCD frame. Prints:
  * the full report (N scene pages and pictures, the SFD pages), seconds and scenes/s;
  * the sizes of index.html, scenes.html and its data script, the largest scene page;
  * a re-run with nothing changed, and one after 10 scenes were processed again;
  * the peer: `rockcat show` (one process per scene, as a user would script it) on 8
    scenes, extrapolated to N.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def build(work: Path, scenes: int, size: int) -> Path:
    """Return a catalogue of ``scenes`` scenes copied from a small processed archive."""
    import pyarrow as pa

    from rockcat.catalog.query import query
    from rockcat.catalog.schema import ROCKS_FILE_SCHEMA
    from rockcat.catalog.store import Catalog
    from rockcat.config import load_config
    from rockcat.scan import scan_roots
    from rockcat.scene import Scene
    from rockcat.synth.archive import synth
    from rockcat.workflows import engine

    synth(work, rover=4, tof=4, seed=3, size=size)
    seed_cat = Catalog(work / "seed-catalog")
    cfg = load_config(None)
    res = scan_roots([str(work / "archive")], cfg.enabled_sources())
    engine.execute(engine.plan(res.scenes, res.problems, seed_cat, cfg), seed_cat, cfg, engine.new_run_id())
    records = query(seed_cat.path, "SELECT * FROM scenes ORDER BY scene_id").to_pylist()
    rock_table = query(seed_cat.path, "SELECT * FROM rocks").to_pandas()
    rocks = {sid: g for sid, g in rock_table.groupby("scene_id")}
    cat = Catalog(work / "catalog")
    run = engine.new_run_id()
    t0 = datetime(2026, 1, 1, tzinfo=timezone.utc)
    with cat.writer(run) as w:
        for i in range(scenes):
            rec = dict(records[i % len(records)])
            sid = f"{rec['scene_id']}#{i:05d}"
            scene = Scene.from_json(rec["scene_json"])
            rec.update(scene_id=sid, run_id=run, processed_at=datetime.now(timezone.utc),
                       scene_json=Scene(sid, scene.kind, scene.source, scene.root, scene.paths, scene.input_hash,
                                        scene.meta, scene.input_stats).to_json())
            if rec["source_kind"] == "rover":
                rec.update(sol=1900 + i // 20, site=100 + i // 40, mission="MER2" if i % 3 else "MER1",
                           acquired_at=t0 + timedelta(hours=i))
            g = rocks.get(records[i % len(records)]["scene_id"])
            part = {"source_kind": rec["source_kind"], "mission": rec["mission"] or "unknown"}
            table = None
            if g is not None:
                g = g.copy()
                g["scene_id"] = sid
                g["rock_id"] = [f"{sid}:{k:04d}" for k in range(len(g))]
                g["run_id"] = run
                for col in ("sol", "site", "mission"):
                    g[col] = rec[col]
                table = pa.Table.from_pandas(g[[f.name for f in ROCKS_FILE_SCHEMA]], schema=ROCKS_FILE_SCHEMA,
                                             preserve_index=False)
            w.commit({k: rec.get(k) for k in rec}, table, part)
    from rockcat.catalog.compact import compact_rock_parts, compact_scenes

    compact_scenes(cat)
    compact_rock_parts(cat)
    return cat.path


def touch(catalog: Path, n: int) -> None:
    """Write new records for ``n`` scenes (as a run that processed them again would)."""
    import pyarrow as pa

    from rockcat.catalog.query import query
    from rockcat.catalog.schema import ROCKS_FILE_SCHEMA
    from rockcat.catalog.store import Catalog
    from rockcat.workflows import engine

    cat = Catalog(catalog)
    recs = query(catalog, f"SELECT * FROM scenes WHERE status = 'ok' ORDER BY scene_id LIMIT {n}").to_pylist()
    run = engine.new_run_id()
    with cat.writer(run) as w:
        for rec in recs:
            rocks = query(catalog, "SELECT * EXCLUDE (source_kind, mission) FROM rocks WHERE scene_id = '"
                          + rec["scene_id"].replace("'", "''") + "'")
            rocks = rocks.set_column(rocks.schema.get_field_index("run_id"), "run_id",
                                     pa.array([run] * rocks.num_rows, pa.string())).cast(ROCKS_FILE_SCHEMA)
            rec.update(run_id=run, processed_at=datetime.now(timezone.utc))
            w.commit(rec, rocks, {"source_kind": rec["source_kind"], "mission": rec["mission"] or "unknown"})


def report(catalog: Path, out: Path, workers: int) -> tuple[float, str]:
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "rockcat.cli", "report", "--catalog", str(catalog), "--out", str(out),
                          "--workers", str(workers), "--no-progress"], capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, run.stdout.strip().splitlines()[0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--size", type=int, default=512, help="synthetic rover frames' size (px)")
    ap.add_argument("--keep", type=Path)
    a = ap.parse_args()
    work = a.keep or Path(tempfile.mkdtemp(prefix="rockcat-report-"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    catalog = build(work, a.scenes, a.size)
    print(f"catalogue of {a.scenes} scenes built in {time.perf_counter() - t0:.1f} s ({catalog})")
    site = work / "site"
    full, line = report(catalog, site, a.workers)
    print(f"full report, {a.workers} workers: {full:.1f} s, {a.scenes / full:.2f} scenes/s  [{line}]")
    kb = lambda p: p.stat().st_size / 1024  # noqa: E731
    pages = list((site / "scene").glob("*.html"))
    print(f"index.html {kb(site / 'index.html'):.0f} KiB, scenes.html {kb(site / 'scenes.html'):.1f} KiB "
          f"+ data/scenes.js {kb(site / 'data' / 'scenes.js'):.0f} KiB, largest scene page "
          f"{max(kb(p) for p in pages):.0f} KiB, thumbnails {sum(kb(p) for p in (site / 'thumbs').iterdir()) / 1024:.0f} MiB")
    same, line = report(catalog, site, a.workers)
    print(f"re-run, nothing changed: {same:.1f} s  [{line}]")
    touch(catalog, 10)
    ten, line = report(catalog, site, a.workers)
    print(f"re-run after 10 scenes were processed again: {ten:.1f} s  [{line}]")
    from rockcat.catalog.query import query

    ids = query(catalog, "SELECT scene_id FROM scenes ORDER BY scene_id LIMIT 8").column(0).to_pylist()
    t1 = time.perf_counter()
    for i, sid in enumerate(ids):
        subprocess.run([sys.executable, "-m", "rockcat.cli", "show", sid, "--catalog", str(catalog),
                        "--out", str(work / f"show{i}.png")], capture_output=True, check=True)
    per = (time.perf_counter() - t1) / len(ids)
    print(f"peer, one `rockcat show` per scene: {per:.2f} s per scene, {per * a.scenes:.0f} s for {a.scenes} "
          f"scenes in one process at a time (no pages)")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
