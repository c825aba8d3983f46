"""Throughput where users run it: mixed synthetic scenes through ``rockcat run``.

    .venv/bin/python benchmarks/workflow_throughput.py [--rover 100] [--tof 100] [--workers N]
                                                       [--data DIR] [--isolated 4]

Generates (once, kept in ``--data``) ``--rover`` 1024 x 1024 FFL + XYZ scenes and
``--tof`` 176 x 144 TOF frames, then, in one run of this script:

1. **the peer, isolated stages**: a fresh Python process runs a few scenes of each kind
   through ``run_pipeline`` with the thread budget a worker of this run gets (cores /
   workers), after a discarded warm-up scene, and prints per-stage medians;
2. **one scene through ``rockcat run``** (its own archive), twice: the first run in a
   fresh ``PREFECT_HOME`` also creates Prefect's database and is reported apart; the
   fixed cost of a run (imports, scan, the temporary Prefect server, the Dask cluster,
   the catalogue commit) is the second run's wall time minus that scene's own
   processing time;
3. **all scenes through ``rockcat run``** into a fresh catalogue, as a user types it.

4. **the real Navcam frames through ``rockcat run``** (``--navcam``, default
   ``../shared/data/mer``; skipped, with a line saying so, where absent), with EDISON
   (``pymeanshift`` in ``.bench/edison``, see the README) segmenting the same 8-bit
   pictures in the same run: the segment stage inside ``run`` against EDISON, per frame.

Prints scenes per minute, per-kind scene and stage medians read from the catalogue's
``scenes.timings`` next to the isolated figures, and the orchestration overhead per
scene: (wall - fixed cost - summed scene seconds / workers) / scenes, which counts
Dask scheduling, result transfer, per-scene commits, the progress bar and any worker
idling at the tail of the run. Targets (issue #31): rover scene <= 4 s median, TOF
frame <= 1 s median, overhead <= 0.1 s per scene, segment <= 0.33 x EDISON on each
Navcam frame.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EDISON = REPO / ".bench" / "edison" / "bin" / "python"
TARGETS = {"rover": 4.0, "tof": 1.0}
OVERHEAD_TARGET = 0.1
EDISON_RATIO_TARGET = 0.33

_ISOLATED = r"""
import json, sys
from pathlib import Path
import numpy as np
from rockcat.config import load_config
from rockcat.process import run_pipeline
from rockcat.scan import scan_roots
cfg = load_config(None)
scenes = sorted(scan_roots([Path(sys.argv[1])], cfg.enabled_sources()).scenes, key=lambda s: s.scene_id)
n = int(sys.argv[2])
out = {}
for kind in ("rover", "tof"):
    group = [s for s in scenes if s.kind == kind][: n + 1]
    if len(group) < 2:
        continue
    run_pipeline(group[0], cfg)  # warm-up: compiled kernels loaded, caches filled
    out[kind] = {s.scene_id: run_pipeline(s, cfg)[1] for s in group[1:]}
print(json.dumps(out))
"""


def _median(xs: list[float]) -> float:
    xs = sorted(xs)
    m = len(xs) // 2
    return xs[m] if len(xs) % 2 else 0.5 * (xs[m - 1] + xs[m])


def _archive(data: Path, rover: int, tof: int) -> Path:
    """Return the cached synthetic archive under ``data`` (written on first use)."""
    src = data / f"mixed_r{rover}_t{tof}"
    if not (src / "archive").exists():
        from rockcat.synth.archive import synth

        t0 = time.perf_counter()
        tmp = src.with_name(src.name + ".part")
        shutil.rmtree(tmp, ignore_errors=True)
        synth(tmp, rover=rover, tof=tof, seed=31)
        tmp.rename(src)
        print(f"generated {rover} rover scenes and {tof} TOF frames in {time.perf_counter() - t0:.0f} s", flush=True)
    return src / "archive"


def _one_scene_archive(archive: Path, dst: Path) -> Path:
    """Hard-link the first rover scene (FFL and its XYZ product) of ``archive`` into ``dst``."""
    ffl = sorted(p for p in archive.rglob("*.IMG") if "FFL" in p.name)[0]
    for p in (ffl, ffl.with_name(ffl.name.replace("FFL", "XYL", 1))):
        if p.exists():
            t = dst / p.relative_to(archive)
            t.parent.mkdir(parents=True, exist_ok=True)
            os.link(p, t)
    return dst


def _run(archive: Path, catalog: Path, workers: int | None, env: dict[str, str]) -> float:
    """Run ``rockcat run`` as a user does; return its wall time (s)."""
    cmd = [str(Path(sys.executable).with_name("rockcat")), "run", str(archive), "--catalog", str(catalog),
           "--no-progress"]
    if workers:
        cmd += ["--workers", str(workers)]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"rockcat run failed ({out.returncode}):\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    return wall


def _navcam_vs_edison(navcam: Path, base: Path, workers: int | None, env: dict[str, str]) -> None:
    """Print, per frame of ``navcam``, the segment stage's seconds inside ``rockcat run``
    and EDISON's on the same 8-bit picture (run here, one after the other)."""
    import numpy as np

    from rockcat.catalog.query import query
    from rockcat.config import load_config
    from rockcat.plugin import sources
    from rockcat.plugins.rover.segment import SegmentParams, to_8bit
    from rockcat.scan import scan_roots

    if not navcam.is_dir():
        print(f"Navcam frames against EDISON: skipped, {navcam} is absent")
        return
    if not EDISON.exists():
        print(f"Navcam frames against EDISON: skipped, no EDISON virtualenv at {EDISON} (benchmarks/README.md)")
        return
    _run(navcam, base / "navcam", workers, env)
    inside = {r["scene_id"]: dict(r["timings"])["segment"] for r in
              query(base / "navcam", "SELECT scene_id, timings FROM scenes WHERE status = 'ok'").to_pylist()}
    cfg = load_config(None)
    print(f"Navcam frames: segment inside rockcat run against EDISON (target <= {EDISON_RATIO_TARGET}):")
    for scene in sorted(scan_roots([navcam], cfg.enabled_sources()).scenes, key=lambda s: s.scene_id):
        img = to_8bit(sources()[scene.source].load(scene)["image_dn"].values, SegmentParams())
        np_in, np_out = base / "edison_in.npy", base / "edison_out.npy"
        np.save(np_in, img)
        out = subprocess.run([str(EDISON), str(REPO / "benchmarks" / "_edison_worker.py"), str(np_in), str(np_out)],
                             capture_output=True, text=True, check=True)
        edison_s = float(out.stdout.split()[0])
        mine = inside.get(scene.scene_id, float("nan"))
        ratio = mine / edison_s
        print(f"    {scene.meta.get('product_id', scene.scene_id):30s} rockcat {mine:5.2f} s  EDISON {edison_s:6.2f} s  ratio {ratio:.3f} "
              f"{'MET' if ratio <= EDISON_RATIO_TARGET else 'MISSED'}")


def _scene_times(catalog: Path) -> list[tuple[str, str, float, dict[str, float]]]:
    """Return (kind, scene id, seconds, timings) of every ok scene of ``catalog``
    (``source_kind`` image counts as rover: the same pipeline without XYZ)."""
    from rockcat.catalog.query import query

    t = query(catalog, "SELECT source_kind AS kind, scene_id, seconds, timings FROM scenes "
                       "WHERE status = 'ok'").to_pylist()
    return [("tof" if r["kind"] == "tof" else "rover", r["scene_id"], r["seconds"], dict(r["timings"])) for r in t]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rover", type=int, default=100)
    ap.add_argument("--tof", type=int, default=100)
    ap.add_argument("--workers", type=int, default=None, help="rockcat run --workers (default: rockcat's)")
    ap.add_argument("--isolated", type=int, default=4, help="scenes of each kind for the isolated peer")
    ap.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "rockcat-throughput")
    ap.add_argument("--navcam", type=Path, default=REPO.parent / "shared" / "data" / "mer",
                    help="real Navcam frames to time against EDISON")
    a = ap.parse_args()
    from rockcat.workflows.cluster import default_workers

    workers = a.workers or default_workers()
    threads = max(1, (os.cpu_count() or 1) // workers)
    a.data.mkdir(parents=True, exist_ok=True)
    archive = _archive(a.data, a.rover, a.tof)
    base = Path(tempfile.mkdtemp(dir=a.data))
    env = {k: v for k, v in os.environ.items() if k != "PREFECT_API_URL"}
    env["PREFECT_HOME"] = str(base / "prefect-home")  # a temporary server, as a first-time user gets
    try:
        # 1. the peer: isolated stages at a worker's thread budget
        iso_env = {**env, "NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads),
                   "OPENBLAS_NUM_THREADS": str(threads)}
        out = subprocess.run([sys.executable, "-c", _ISOLATED, str(archive), str(a.isolated)], env=iso_env,
                             capture_output=True, text=True, check=True)
        isolated = json.loads(out.stdout.strip().splitlines()[-1])
        # 2. the fixed cost of a run: the first ever run in a Prefect home also creates its
        # database, so it is timed apart and the cost is read from the second
        one = _one_scene_archive(archive, base / "one")
        first = _run(one, base / "cat0", a.workers, env)
        wall1 = _run(one, base / "cat1", a.workers, env)
        fixed = wall1 - sum(s for _, _, s, _ in _scene_times(base / "cat1"))
        # 3. every scene
        wall = _run(archive, base / "cat", a.workers, env)
        rows = _scene_times(base / "cat")
        _report(a, workers, threads, wall, first, fixed, rows, isolated)
        # 4. the real Navcam frames against EDISON
        _navcam_vs_edison(a.navcam, base, a.workers, env)
    finally:
        shutil.rmtree(base / "prefect-home", ignore_errors=True)
    shutil.rmtree(base, ignore_errors=True)
    return 0


def _report(a, workers: int, threads: int, wall: float, first: float, fixed: float, rows, isolated) -> None:
    """Print the throughput, the overhead and the per-stage medians against the peer."""
    n = len(rows)
    busy = sum(s for _, _, s, _ in rows)
    overhead = (wall - fixed - busy / workers) / max(n, 1)
    print(f"rockcat run: {n} scenes ({a.rover} rover, {a.tof} TOF) on {workers} workers x {threads} thread(s), "
          f"wall {wall:.0f} s, {60 * n / wall:.1f} scenes / min")
    print(f"fixed cost of a run (one scene, wall minus its processing): {fixed:.1f} s; "
          f"the first ever run in a fresh PREFECT_HOME: {first:.1f} s wall")
    ok = overhead <= OVERHEAD_TARGET
    print(f"orchestration overhead per scene: {overhead:.3f} s (target <= {OVERHEAD_TARGET} s) "
          f"{'MET' if ok else 'MISSED'}")
    for kind, target in TARGETS.items():
        mine = {sid: (s, t) for k, sid, s, t in rows if k == kind}
        if not mine:
            continue
        med = _median([s for s, _ in mine.values()])
        print(f"{kind}: scene median {med:.2f} s inside run over {len(mine)} scenes (target <= {target:g} s) "
              f"{'MET' if med <= target else 'MISSED'}")
        peer = {sid: t for sid, t in isolated.get(kind, {}).items() if sid in mine}
        if not peer:
            continue
        inside_same = _median([mine[sid][0] for sid in peer])
        alone = _median([sum(t.values()) for t in peer.values()])
        print(f"    the {len(peer)} isolated scenes ({threads} thread(s)): inside run {inside_same:.2f} s, "
              f"isolated {alone:.2f} s, inside / isolated {inside_same / alone:.2f}")
        for stage in (k for k in next(iter(peer.values())) if k != "total"):
            inside = _median([mine[sid][1].get(stage, 0.0) for sid in peer])
            print(f"    {stage:10s} inside {inside:6.3f} s   isolated {_median([t[stage] for t in peer.values()]):6.3f} s")


if __name__ == "__main__":
    sys.exit(main())
