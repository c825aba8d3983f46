"""Workflow overhead: flow start-up and per-scene orchestration cost, 1 and 2 workers.

    .venv/bin/python benchmarks/workflow_overhead.py [--sizes 50 200] [--px 128]

Starts a real Prefect server on 127.0.0.1 (the flow and nothing else talks to it),
generates small synthetic scenes (``--px`` pixels: cheap to process, so the figures
are dominated by orchestration), and runs the flow on 1 and 2 LocalCluster workers.
Reports: flow start-up (an empty archive), wall time per scene, processing time per
scene (sum of the scenes' own timings / workers) and the difference — the
orchestration overhead per scene (scan, plan, Dask submit/gather, two atomic Parquet
commits, progress). Also the start-up of Prefect's temporary server for comparison.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 200])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--px", type=int, default=128)
    a = ap.parse_args()
    from prefect_server import PrefectServer

    from rockcat.synth.archive import synth

    base = Path(tempfile.mkdtemp())
    code = ("import time,sys; t=time.perf_counter(); from rockcat.workflows.flow import reprocess; "
            "reprocess(roots=[sys.argv[1]], catalog=sys.argv[2], workers=0); print(time.perf_counter()-t)")
    (base / "empty").mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PREFECT_API_URL"}
    env["PREFECT_HOME"] = str(base / "ephemeral-home")
    out = subprocess.run([sys.executable, "-c", code, str(base / "empty"), str(base / "c0")], env=env,
                         capture_output=True, text=True)
    print(f"flow start-up, temporary Prefect server (first ever): {float(out.stdout.split()[-1]):.1f} s")
    out = subprocess.run([sys.executable, "-c", code, str(base / "empty"), str(base / "c0b")], env=env,
                         capture_output=True, text=True)
    print(f"flow start-up, temporary Prefect server (again):      {float(out.stdout.split()[-1]):.1f} s")
    home = base / "home"
    home.mkdir()
    server = PrefectServer(home)
    print(f"prefect server start: healthy after {server.startup_s:.1f} s")
    os.environ["PREFECT_API_URL"] = server.url
    os.environ["PREFECT_HOME"] = str(home)
    try:
        out = subprocess.run([sys.executable, "-c", code, str(base / "empty"), str(base / "c1")],
                             env={**os.environ}, capture_output=True, text=True)
        print(f"flow start-up with a running server (fresh process):  {float(out.stdout.split()[-1]):.2f} s")
        from rockcat.catalog.query import query
        from rockcat.workflows.flow import reprocess

        t0 = time.perf_counter()
        reprocess(roots=[str(base / "empty")], catalog=str(base / "c2"), workers=0)
        print(f"flow run on an empty archive, warm process:           {time.perf_counter() - t0:.2f} s")
        print(f"{'scenes':>6s} {'workers':>7s} {'wall s':>7s} {'wall/scene':>10s} {'proc/scene':>10s} {'overhead/scene':>14s}")
        for n in a.sizes:
            arch = base / f"a{n}"
            synth(arch, rover=n, tof=0, seed=77, size=a.px)
            for w in a.workers:
                cat = base / f"cat{n}-{w}"
                t0 = time.perf_counter()
                s = reprocess(roots=[str(arch / "archive")], catalog=str(cat), workers=w)
                wall = time.perf_counter() - t0
                proc = sum(query(cat, "SELECT seconds FROM scenes").column(0).to_pylist())
                assert s["ok"] == n, s
                print(f"{n:6d} {w:7d} {wall:7.1f} {wall / n:10.3f} {proc / n / w:10.3f} {(wall - proc / w) / n:14.3f}",
                      flush=True)
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
