"""Getting a Dask client: a LocalCluster sized to the machine, or an existing scheduler."""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator


def default_workers() -> int:
    """Return the default worker count: one process per core."""
    return max(1, os.cpu_count() or 1)


@contextmanager
def dask_client(workers: int | None = None, address: str | None = None) -> Iterator[object]:
    """Yield a ``distributed.Client``.

    With ``address`` (``tcp://host:8786``) it connects to a running ``dask scheduler``:
    moving from a laptop to a cluster changes only that. Otherwise it starts a
    LocalCluster of ``workers`` single-threaded worker processes on 127.0.0.1, each
    with its compiled kernels limited to its share of the cores, glibc's allocator
    left as in a plain process (not Dask's 64 KiB trim threshold) and no dashboard.
    """
    from distributed import Client, LocalCluster

    if address:
        client = Client(address, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    import logging

    for name in ("distributed", "distributed.scheduler", "distributed.nanny", "distributed.core"):
        logging.getLogger(name).setLevel(logging.WARNING)  # keep the user's terminal for the progress bar
    import dask

    n = workers or default_workers()
    threads = max(1, (os.cpu_count() or 1) // n)
    env = {"NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads), "OPENBLAS_NUM_THREADS": str(threads)}
    # Dask starts workers with glibc's trim threshold at 64 KiB, which also fixes its mmap
    # threshold: every array over 128 KiB is then mapped, page-faulted and unmapped anew,
    # scene after scene. Unset, glibc recycles them as any process does (the nannies read
    # this when they are made, restarts included).
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, env=env, silence_logs=40)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()
