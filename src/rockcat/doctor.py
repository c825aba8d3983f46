"""``rockcat doctor``: is this installation and this machine ready for an unattended run?

Each check returns one line: what was checked and, when it fails, what to do. Nothing is
written anywhere (the Prefect check starts and stops a temporary server when no
``PREFECT_API_URL`` is set, as a run would).
"""

from __future__ import annotations

import importlib
import os
import shutil
import sys
import urllib.request
from dataclasses import dataclass
from pathlib import Path

MIN_FREE_BYTES = 1 << 30  # a catalogue's disk with less free space than this fails the check
PACKAGES = ("numpy", "scipy", "skimage", "xarray", "pdr", "pyarrow", "duckdb", "prefect", "distributed", "open3d")


@dataclass(frozen=True)
class Check:
    """One check's outcome: ``ok``, what was checked (``name``) and a one-line ``detail``."""

    name: str
    ok: bool
    detail: str


def _package(name: str) -> Check:
    try:
        mod = importlib.import_module(name)
    except OSError as e:  # a shared library missing: Open3D without libusb
        hint = " (install libusb-1.0-0: sudo apt-get install libusb-1.0-0)" if "libusb" in str(e) else ""
        return Check(f"import {name}", False, f"{e}{hint}")
    except ImportError as e:
        return Check(f"import {name}", False, f"{e} (reinstall: pip install -e .)")
    return Check(f"import {name}", True, getattr(mod, "__version__", "installed"))


def _plugins() -> Check:
    from rockcat.config import load_config

    try:
        cfg = load_config(None)
    except Exception as e:  # a broken plugin or configuration: say which
        return Check("plugins", False, f"{type(e).__name__}: {e}")
    missing = f"; no plugin for {', '.join(cfg.missing)}" if cfg.missing else ""
    return Check("plugins", not cfg.missing, f"pipelines {', '.join(sorted(cfg.pipelines))}{missing}")


def _prefect(start_server: bool) -> Check:
    url = os.environ.get("PREFECT_API_URL")
    if url:
        try:
            with urllib.request.urlopen(url.rstrip("/") + "/health", timeout=10) as r:
                return Check("Prefect API", r.status == 200, f"{url} answers")
        except OSError as e:
            return Check("Prefect API", False, f"{url} does not answer ({e}): start it (prefect server start) or unset "
                                               "PREFECT_API_URL to use a temporary server")
    if not start_server:
        return Check("Prefect API", True, "no PREFECT_API_URL: runs start a temporary server (not tried: --no-server)")
    from prefect.server.api.server import SubprocessASGIServer

    server = SubprocessASGIServer()
    try:
        server.start(timeout=int(os.environ.get("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "90")))
        return Check("Prefect API", True, "no PREFECT_API_URL: a temporary server starts")
    except Exception as e:
        return Check("Prefect API", False, f"a temporary server did not start ({str(e)[:200]}): set PREFECT_API_URL to "
                                           "a running server")
    finally:
        server.stop()


def _catalog(catalog: str) -> list[Check]:
    from rockcat.workflows.preflight import catalog_problem

    problem = catalog_problem(catalog)
    out = [Check("catalogue folder", problem is None, problem or f"{catalog} writable")]
    where = Path(catalog) if Path(catalog).exists() else Path(catalog).absolute().parent
    if where.exists():
        free = shutil.disk_usage(where).free
        out.append(Check("disk space", free >= MIN_FREE_BYTES, f"{free / 2 ** 30:.1f} GiB free at {where}"
                         + ("" if free >= MIN_FREE_BYTES else f" (under {MIN_FREE_BYTES / 2 ** 30:.0f} GiB)")))
    return out


def checks(catalog: str | None = None, roots: list[str] | None = None, dask_address: str | None = None,
           start_server: bool = True) -> list[Check]:
    """Return every check's outcome, in the order they are printed."""
    from rockcat.workflows.preflight import dask_problem, root_problem

    out = [Check("python", sys.version_info >= (3, 11), sys.version.split()[0])]
    out += [_package(name) for name in PACKAGES]
    out.append(_plugins())
    out.append(_prefect(start_server))
    if dask_address:
        problem = dask_problem(dask_address)
        out.append(Check("Dask scheduler", problem is None, problem or f"{dask_address} reachable"))
    for r in roots or []:
        problem = root_problem(r)
        out.append(Check("archive root", problem is None, problem or f"{r} readable"))
    if catalog:
        out += _catalog(catalog)
    return out
