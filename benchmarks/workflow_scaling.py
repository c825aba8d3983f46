"""Scaling: archives of 8, 32 and 128 full rover scenes through the workflow on 2 workers.

    .venv/bin/python benchmarks/workflow_scaling.py [--sizes 8 32 128] [--px 1024] [--data DIR]

Generates (once, kept in ``--data``) the largest archive of synthetic 1024 x 1024
FFL + XYZ scenes; each smaller archive holds the first N of its scenes (hard links).
For each size: a real Prefect server on 127.0.0.1, a real ``dask scheduler`` and two
``dask worker`` processes (one thread each, fresh for each size so that their peak
memory is that run's), the ``rockcat-reprocess`` flow against them. Prints wall time,
wall time per scene, the scenes' mean own processing time (one worker thread each:
two scenes run at once), and each worker's peak resident memory (``ru_maxrss``, read on the worker after the run).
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


def _archive(src: Path, dst: Path, n: int) -> None:
    """Hard-link the first ``n`` FFL products of ``src`` (with their XYL) into ``dst``."""
    ffl = sorted(p for p in src.rglob("*.IMG") if "FFL" in p.name)[:n]
    for f in ffl:
        for p in (f, f.with_name(f.name.replace("FFL", "XYL", 1))):
            if p.exists():
                t = dst / p.relative_to(src)
                t.parent.mkdir(parents=True, exist_ok=True)
                os.link(p, t)


def _cluster(log: Path):
    from distributed import Client
    from prefect_server import free_port

    bin_ = Path(sys.executable).parent
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    out = open(log, "w")
    procs = [subprocess.Popen([str(bin_ / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=out, stderr=subprocess.STDOUT)]
    for i in range(2):
        procs.append(subprocess.Popen([str(bin_ / "dask"), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                       "--memory-limit", "0", "--host", "127.0.0.1", "--no-dashboard",
                                       "--name", f"w{i}"], stdout=out, stderr=subprocess.STDOUT))
    t0 = time.time()
    while True:
        try:
            with Client(addr, timeout="5s") as c:
                if len(c.scheduler_info()["workers"]) == 2:
                    return addr, procs
        except OSError:
            pass
        if time.time() - t0 > 120:
            raise RuntimeError(log.read_text()[-2000:])
        time.sleep(0.5)


def _peak_rss(addr: str) -> list[float]:
    from distributed import Client

    def rss() -> float:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    with Client(addr) as c:
        return sorted(c.run(rss).values())


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 32, 128])
    ap.add_argument("--px", type=int, default=1024)
    ap.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "rockcat-scaling")
    a = ap.parse_args()
    from prefect_server import PrefectServer

    from rockcat.synth.archive import synth

    full = a.data / f"src{max(a.sizes)}_{a.px}"
    if not (full / "archive").exists():
        t0 = time.perf_counter()
        synth(full, rover=max(a.sizes), tof=0, seed=11, size=a.px)
        print(f"generated {max(a.sizes)} scenes in {time.perf_counter() - t0:.0f} s", flush=True)
    base = Path(tempfile.mkdtemp(dir=a.data))
    home = base / "prefect"
    home.mkdir()
    server = PrefectServer(home)
    os.environ["PREFECT_API_URL"] = server.url
    os.environ["PREFECT_HOME"] = str(home)
    from rockcat.workflows.flow import reprocess  # after the environment names the server

    print(f"{'scenes':>6s} {'wall s':>8s} {'s/scene':>8s} {'proc s/scene':>12s} {'peak RSS per worker (MiB)':>27s}")
    try:
        for n in a.sizes:
            arch = base / f"a{n}"
            _archive(full / "archive", arch, n)
            addr, procs = _cluster(base / f"dask{n}.log")
            try:
                t0 = time.perf_counter()
                s = reprocess(roots=[str(arch)], catalog=str(base / f"cat{n}"), dask_address=addr)
                wall = time.perf_counter() - t0
                rss = _peak_rss(addr)
            finally:
                for p in procs[::-1]:
                    p.terminate()
                for p in procs:
                    p.wait(30)
            from rockcat.catalog.query import query

            proc = query(base / f"cat{n}", "SELECT avg(seconds) AS s FROM scenes").column(0)[0].as_py()
            print(f"{n:6d} {wall:8.1f} {wall / n:8.2f} {proc:12.2f} {' / '.join(f'{r:.0f}' for r in rss):>27s}"
                  f"   (ok {s['ok']}, failed {s['failed']}, rocks {s['rocks']})", flush=True)
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
