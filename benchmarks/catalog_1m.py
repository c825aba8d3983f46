"""Catalogue at scale: 1,000,000 rocks over 10,000 scenes (20 overlapping frames per
site, every rock and frame in its site's frame); `rockcat sfd` — with its overlap
counting — and a group-by query timed on this machine, with peak memory.

    .venv/bin/python benchmarks/catalog_1m.py [--rocks 1000000 --scenes 10000] [--keep DIR]

Builds the catalogue with the real writer (one rocks part per scene), then merges the
scenes records and the rocks parts as every run ends (`compact_scenes`,
`compact_rock_parts`): the catalogue as a night's run leaves it; then `rockcat compact`),
then times, each in a fresh process (peak RSS from getrusage):
  * the size-frequency analysis (`rockcat sfd`, CSV + PNG + Golombek-Rapp fit, each
    rock and each piece of ground counted once), and the same with `--no-dedupe`,
  * `SELECT sol, count(*), median(diameter_m) FROM rocks GROUP BY sol`,
both on the catalogue as the run left it and after `rockcat compact`.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pyarrow as pa

REPO = Path(__file__).resolve().parents[1]
RC = [sys.executable, "-m", "rockcat.cli"]
FRAMES_PER_SITE = 20


def build(path: Path, rocks: int, scenes: int) -> float:
    from rockcat.catalog.schema import ROCKS_FILE_SCHEMA, SCENES_SCHEMA
    from rockcat.catalog.store import Catalog

    from rockcat.catalog.coverage import COVERAGE_CELL_M, RANGE_BAND_M, banded_cells, cell_runs, run_bands

    rng = np.random.default_rng(0)
    per = rocks // scenes
    gx, gy = np.meshgrid(np.arange(0, 20, COVERAGE_CELL_M), np.arange(0, 10, COVERAGE_CELL_M))
    footprint = np.column_stack([gx.ravel(), gy.ravel()]) + COVERAGE_CELL_M / 2  # 200 m^2
    t0 = time.perf_counter()
    cat = Catalog(path)
    now = datetime.now(timezone.utc)
    with cat.writer("bench") as w:
        for s in range(scenes):
            sid = f"MER2:BENCH{s:06d}"
            site = s // FRAMES_PER_SITE
            if s % FRAMES_PER_SITE == 0:  # the site's rocks: 0.8 per m^2 over 30 x 20 m
                pop_xy = rng.uniform(0, 1, (480, 2)) * [30, 20]
                pop_d = 0.05 + rng.exponential(0.12, 480)
            origin = rng.uniform(0, 10, 2)  # frames of a site overlap by about half
            camera = origin + [-2.0, 5.0]  # looking along +x at its 20 x 10 m of ground
            inside = np.flatnonzero(((pop_xy >= origin) & (pop_xy < origin + [20, 10])).all(axis=1))
            seen = rng.choice(inside, per, replace=len(inside) < per)  # each frame sees rocks of its ground
            xy = pop_xy[seen] + rng.normal(0, 0.03, (per, 2))
            ground = footprint + origin
            band = (np.linalg.norm(ground - camera, axis=1) // RANGE_BAND_M).astype(np.int8)
            d = pop_d[seen] * rng.uniform(0.95, 1.05, per)
            cols = {f.name: pa.nulls(per, f.type) for f in ROCKS_FILE_SCHEMA}
            cols.update({
                "rock_id": pa.array([f"{sid}:{i:04d}" for i in range(per)]),
                "scene_id": pa.array([sid] * per), "run_id": pa.array(["bench"] * per),
                "sol": pa.array(np.full(per, 1800 + s % 300, np.int32)),
                "diameter_m": pa.array(d), "width_m": pa.array(d), "height_m": pa.array(d * 0.5),
                "range_m": pa.array(np.linalg.norm(xy - camera, axis=1)), "angularity": pa.array(rng.random(per) * 0.1),
                "circularity": pa.array(rng.random(per)), "method": pa.array(["small"] * per),
                "site": pa.array(np.full(per, site, np.int32)), "site_frame": pa.array(["SITE_FRAME"] * per),
                "site_x_m": pa.array(xy[:, 0]), "site_y_m": pa.array(xy[:, 1]),
            })
            table = pa.table(cols, schema=ROCKS_FILE_SCHEMA)
            row = {f.name: None for f in SCENES_SCHEMA}
            row.update(scene_id=sid, source_kind="rover", status="ok", run_id="bench", n_rocks=per, sol=1800 + s % 300,
                       imaged_area_m2=200.0, processed_at=now, input_hash="h", pipeline_hash="p",
                       site=site, site_frame="SITE_FRAME", coverage_cell_m=COVERAGE_CELL_M)
            keys, bands = banded_cells(ground, band, COVERAGE_CELL_M)
            starts, lengths = cell_runs(keys, bands)
            row.update(coverage_starts=starts.tolist(), coverage_lengths=lengths.tolist(),
                       coverage_bands=run_bands(keys, bands, starts).tolist(),
                       area_by_range_m2=(np.bincount(band, minlength=30) * COVERAGE_CELL_M ** 2).tolist())
            w.commit(row, table, {"source_kind": "rover", "mission": "MER2"})
        from rockcat.catalog.compact import compact_rock_parts, compact_scenes

        compact_scenes(cat)  # as every run ends: one scenes file,
        compact_rock_parts(cat)  # and the per-scene rocks parts merged past MAX_ROCK_PARTS
    return time.perf_counter() - t0


def timed(cmd: list[str]) -> tuple[float, float, str]:
    code = ("import resource, subprocess, sys, time; t=time.perf_counter(); "
            "r=subprocess.run(sys.argv[1:], capture_output=True, text=True); dt=time.perf_counter()-t; "
            "m=resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss/1024; "
            "print(f'{dt:.3f} {m:.0f}'); print(r.stdout[-300:], r.stderr[-300:], file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", code, *cmd], capture_output=True, text=True)
    dt, mem = out.stdout.split()
    return float(dt), float(mem), out.stderr.strip()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rocks", type=int, default=1_000_000)
    ap.add_argument("--scenes", type=int, default=10_000)
    ap.add_argument("--keep")
    a = ap.parse_args()
    base = Path(a.keep) if a.keep else Path(tempfile.mkdtemp())
    cat = base / "cat"
    if not cat.exists():
        print(f"building {a.rocks} rocks over {a.scenes} scenes ...", flush=True)
        print(f"  write: {build(cat, a.rocks, a.scenes):.1f} s (one atomic part per scene)", flush=True)
    group = "SELECT sol, count(*) AS n, median(diameter_m) AS d FROM rocks GROUP BY sol ORDER BY sol"
    for label in ("as run leaves it", "compacted"):
        if label == "compacted":
            t0 = time.perf_counter()
            subprocess.run(RC + ["compact", "--catalog", str(cat)], check=True, capture_output=True)
            print(f"  compact: {time.perf_counter() - t0:.1f} s")
        for name, cmd in (("sfd", RC + ["sfd", "--catalog", str(cat), "--out", str(base / "sfd")]),
                          ("sfd plain", RC + ["sfd", "--catalog", str(cat), "--out", str(base / "sfd"), "--no-dedupe"]),
                          ("sfd <10 m", RC + ["sfd", "--catalog", str(cat), "--out", str(base / "sfd"), "--max-range", "10"]),
                          ("group-by", RC + ["query", "--catalog", str(cat), group, "--max-rows", "5"])):
            dt, mem, err = timed(cmd)
            print(f"{label:18s} {name:9s} {dt:6.2f} s (process total, incl. start-up)  peak RSS {mem:6.0f} MiB", flush=True)
    # in-process time of the work itself, without interpreter start-up
    from rockcat.catalog.query import query
    from rockcat.catalog.sfd import from_catalog

    t0 = time.perf_counter()
    sfd = from_catalog(cat)
    t1 = time.perf_counter()
    plain = from_catalog(cat, dedupe=False)
    t2 = time.perf_counter()
    query(cat, group)
    t3 = time.perf_counter()
    near = from_catalog(cat, max_range_m=10)
    t4 = time.perf_counter()
    print(f"in-process (compacted): sfd compute {t1 - t0:.2f} s ({sfd.duplicates} repeat observations, "
          f"area {sfd.area_m2:.0f} of {sfd.summed_area_m2:.0f} m^2), without dedupe {t2 - t1:.2f} s, "
          f"within 10 m {t4 - t3:.2f} s ({near.diameters_m.size} rocks over {near.area_m2:.0f} m^2), "
          f"group-by {t3 - t2:.2f} s, peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    if not a.keep:
        shutil.rmtree(base)
    return 0


if __name__ == "__main__":
    sys.exit(main())
