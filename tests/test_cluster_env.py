"""The LocalCluster that `rockcat run` starts: each worker's thread budget is its share
of the cores (Open3D's too, which reads no environment variable), and glibc's allocator
is left as in a plain process (Dask's default ``MALLOC_TRIM_THRESHOLD_`` makes every
large array be mapped and unmapped anew)."""

import os

import pytest

from rockcat.workflows.cluster import dask_client

pytestmark = pytest.mark.slow  # starts worker processes


def _env() -> tuple[str | None, str | None, str | None, int]:
    from rockcat.plugins.tof.open3d_threads import open3d

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("NUMBA_NUM_THREADS"),
            os.environ.get("OMP_NUM_THREADS"), open3d().utility.get_max_threads())


def test_workers_share_the_cores_and_keep_glibc_defaults():
    cores = os.cpu_count() or 1
    with dask_client(workers=2) as client:
        envs = list(client.run(_env).values())
    threads = max(1, cores // 2)
    assert envs == [(None, str(threads), str(threads), threads)] * 2


def test_open3d_takes_the_openmp_budget_of_its_process():
    """Open3D's TBB threads follow ``OMP_NUM_THREADS`` (in a fresh process: the limit is
    process-wide), and keep Open3D's default without it."""
    import subprocess
    import sys

    ours = "from rockcat.plugins.tof.open3d_threads import open3d; print(open3d().utility.get_max_threads())"
    plain = "import open3d; print(open3d.utility.get_max_threads())"
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}

    def run(code: str, **extra: str) -> str:
        return subprocess.run([sys.executable, "-c", code], env={**env, **extra}, capture_output=True, text=True,
                              check=True).stdout.strip()

    assert run(ours, OMP_NUM_THREADS="1") == "1"
    assert run(ours, OMP_NUM_THREADS="2") == "2"
    assert run(ours) == run(plain)


def test_the_worker_config_for_hand_started_workers_unsets_the_trim_threshold(tmp_path):
    """``deploy/dask/rockcat-worker.yaml`` (``DASK_CONFIG``) does for ``dask worker`` what the
    LocalCluster does itself."""
    import subprocess
    import sys
    from pathlib import Path

    cfg = Path(__file__).resolve().parents[1] / "deploy" / "dask"
    code = ("import dask, distributed; "
            "print(repr(dask.config.get('distributed.nanny.pre-spawn-environ').get('MALLOC_TRIM_THRESHOLD_', 'absent')))")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "DASK_CONFIG": str(cfg)},
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "None"
