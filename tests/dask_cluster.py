"""A real ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 for the tests,
with workers that can be killed and started again mid-run."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from prefect_server import free_port

BIN = Path(sys.executable).parent


class DaskCluster:
    """A scheduler and named single-threaded workers (no nanny: killing a worker's
    process loses the worker, as a crashed or OOM-killed host would)."""

    def __init__(self, log_dir: Path, workers: int = 2):
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.log = open(log_dir / "dask.log", "w")
        self.scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                                           str(self.port), "--no-dashboard"], stdout=self.log, stderr=subprocess.STDOUT)
        self.workers: dict[str, subprocess.Popen] = {}
        self._started = 0
        for _ in range(workers):
            self.start_worker()
        self.wait_for(workers)

    def start_worker(self) -> str:
        """Start one more worker; return its name."""
        name = f"w{self._started}"
        self._started += 1
        self.workers[name] = subprocess.Popen(
            [str(BIN / "dask"), "worker", self.address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
             "--no-dashboard", "--name", name], stdout=self.log, stderr=subprocess.STDOUT)
        return name

    def kill_worker(self, name: str) -> None:
        """SIGKILL a worker's process (no goodbye to the scheduler)."""
        p = self.workers.pop(name)
        p.send_signal(signal.SIGKILL)
        p.wait(20)

    def wait_for(self, n: int, timeout: float = 90.0) -> None:
        """Wait until the scheduler sees ``n`` workers."""
        from distributed import Client

        t0 = time.time()
        while True:
            try:
                with Client(self.address, timeout="5s") as c:
                    if len(c.scheduler_info()["workers"]) == n:
                        return
            except OSError:
                pass
            if time.time() - t0 > timeout:
                raise RuntimeError(f"{n} Dask workers not up in {timeout} s")
            time.sleep(0.5)

    def stop(self) -> None:
        for p in [*self.workers.values(), self.scheduler]:
            p.terminate()
        for p in [*self.workers.values(), self.scheduler]:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
        self.log.close()
