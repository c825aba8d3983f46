"""Losing Dask workers mid-run on a real scheduler: a lost worker costs no scene (its
scenes are resubmitted), and a run whose every worker died finishes when a worker
comes back (each task carries its configuration, so nothing lost with a worker is
needed again)."""

import threading
import time

import pytest

from dask_cluster import DaskCluster
from rockcat.catalog.query import query
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]


@pytest.fixture(scope="module")
def six_scenes(tmp_path_factory):
    from rockcat.synth.archive import synth

    out = tmp_path_factory.mktemp("six")
    synth(out, rover=6, tof=0, seed=11, size=256)
    return out / "archive"


def _when_first_scene_is_catalogued(cat, action) -> threading.Thread:
    """Start a thread that runs ``action`` once the first scene part is on disk."""

    def watch():
        t0 = time.time()
        while time.time() - t0 < 300:
            if (cat / "scenes").exists() and any((cat / "scenes").rglob("*.parquet")):
                action()
                return
            time.sleep(0.05)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def test_a_lost_worker_loses_no_scene(tmp_path, six_scenes):
    from rockcat.workflows.flow import reprocess

    cluster = DaskCluster(tmp_path, workers=2)
    cat = tmp_path / "cat"
    try:
        watcher = _when_first_scene_is_catalogued(cat, lambda: cluster.kill_worker("w0"))
        s = reprocess(roots=[str(six_scenes)], catalog=str(cat), dask_address=cluster.address)
        watcher.join()
        assert "w0" not in cluster.workers  # it was killed mid-run
    finally:
        cluster.stop()
    assert s["ok"] == 6 and s["failed"] == 0
    assert query(cat, "SELECT count(*) FROM scenes WHERE status = 'ok'").column(0)[0].as_py() == 6


def test_a_run_whose_workers_all_died_finishes_when_one_comes_back(tmp_path, six_scenes):
    from rockcat.workflows.flow import reprocess

    cluster = DaskCluster(tmp_path, workers=2)
    cat = tmp_path / "cat"

    def kill_all_then_start_one():
        cluster.kill_worker("w0")
        cluster.kill_worker("w1")
        time.sleep(3)
        cluster.start_worker()

    try:
        watcher = _when_first_scene_is_catalogued(cat, kill_all_then_start_one)
        s = reprocess(roots=[str(six_scenes)], catalog=str(cat), dask_address=cluster.address)
        watcher.join()
        assert set(cluster.workers) == {"w2"}
    finally:
        cluster.stop()
    assert s["ok"] == 6 and s["failed"] == 0
