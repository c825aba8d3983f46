"""Open3D with its threads bounded like the other compiled kernels'.

Open3D (0.19 and later) runs its parallel loops on oneAPI TBB, which reads no
environment variable: in a worker process whose share of the cores is one, its normal
estimation still used every core (2.9 s of CPU in 1.5 s on this 2-core machine), so
two workers side by side oversubscribed the cores and a TOF frame took 1.3-1.4x its
time alone. :func:`open3d` applies the process's OpenMP budget (``OMP_NUM_THREADS``,
which ``rockcat run`` sets per worker and a hand-started worker takes from its
environment) through ``open3d.utility.set_max_threads``; without it Open3D keeps its
default.
"""

from __future__ import annotations

import os
from functools import lru_cache
from types import ModuleType


@lru_cache(maxsize=1)
def open3d() -> ModuleType:
    """Return the ``open3d`` module, its CPU threads limited to ``OMP_NUM_THREADS`` when
    that is set to a positive integer (once per process)."""
    import open3d as o3d

    budget = os.environ.get("OMP_NUM_THREADS", "").strip()
    if budget.isdigit() and int(budget) > 0 and hasattr(o3d.utility, "set_max_threads"):
        o3d.utility.set_max_threads(int(budget))
    return o3d
