"""A run on a real `dask scheduler` with two `dask worker` processes on 127.0.0.1
gives a catalogue row-for-row equal to the in-process run."""

import pytest

from dask_cluster import DaskCluster
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]
VOLATILE = {"run_id", "processed_at"}


def _rows(cat):
    from rockcat.catalog.query import query

    cols = [c for c in query(cat, "SELECT * FROM rocks LIMIT 0").column_names if c not in VOLATILE]
    return query(cat, f"SELECT {', '.join(cols)} FROM rocks ORDER BY rock_id").to_pylist()


@pytest.fixture()
def dask_cluster(tmp_path):
    cluster = DaskCluster(tmp_path, workers=2)
    yield cluster.address
    cluster.stop()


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
