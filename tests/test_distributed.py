"""A run on a real `dask scheduler` with two `dask worker` processes on 127.0.0.1
gives a catalogue row-for-row equal to the in-process run."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

from prefect_server import free_port

pytestmark = pytest.mark.slow
VOLATILE = {"run_id", "processed_at"}


def _rows(cat):
    from rockcat.catalog.query import query

    cols = [c for c in query(cat, "SELECT * FROM rocks LIMIT 0").column_names if c not in VOLATILE]
    return query(cat, f"SELECT {', '.join(cols)} FROM rocks ORDER BY rock_id").to_pylist()


@pytest.fixture()
def dask_cluster(tmp_path):
    bin_ = Path(sys.executable).parent
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    logs = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([str(bin_ / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=logs, stderr=subprocess.STDOUT)]
    for i in range(2):
        procs.append(subprocess.Popen([str(bin_ / "dask"), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                       "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"],
                                      stdout=logs, stderr=subprocess.STDOUT))
    from distributed import Client

    t0 = time.time()
    while True:
        try:
            with Client(addr, timeout="5s") as c:
                if len(c.scheduler_info()["workers"]) == 2:
                    break
        except OSError:
            pass
        if time.time() - t0 > 90:
            raise RuntimeError((tmp_path / "dask.log").read_text()[-3000:])
        time.sleep(0.5)
    yield addr
    for p in procs[::-1]:
        p.terminate()
    for p in procs:
        try:
            p.wait(20)
        except subprocess.TimeoutExpired:
            p.kill()
    logs.close()


def test_distributed_run_equals_local_run(tmp_path, small_archive, dask_cluster):
    from rockcat.workflows.flow import reprocess

    local = reprocess(roots=[str(small_archive / "archive")], catalog=str(tmp_path / "local"), workers=0)
    dist = reprocess(roots=[str(small_archive / "archive")], catalog=str(tmp_path / "dist"), dask_address=dask_cluster)
    assert local["ok"] == dist["ok"] == 3 and local["rocks"] == dist["rocks"] > 0
    assert _rows(tmp_path / "local") == _rows(tmp_path / "dist")


def test_local_cluster_run_equals_in_process_run(tmp_path, small_archive):
    from rockcat.workflows.flow import reprocess

    reprocess(roots=[str(small_archive / "archive")], catalog=str(tmp_path / "a"), workers=0)
    s = reprocess(roots=[str(small_archive / "archive")], catalog=str(tmp_path / "b"), workers=2)
    assert s["ok"] == 3
    assert _rows(tmp_path / "a") == _rows(tmp_path / "b")
