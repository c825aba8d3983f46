"""Checks a run makes before it starts anything (Prefect server, Dask cluster, catalogue).

A nightly deployment with a mistyped root or a catalogue on a missing disk must fail
at once with one line saying so, and write nothing: not record the missing root as a
failed scene, not create folders nobody asked for.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from urllib.parse import urlparse

from rockcat.config import PipelineConfig, load_config
from rockcat.errors import RockcatError

DASK_CONNECT_TIMEOUT_S = 5.0


def root_problem(root: str | Path) -> str | None:
    """Return why ``root`` cannot be scanned (one phrase naming it), or None."""
    p = Path(root)
    if not p.exists():
        return f"{root}: archive root does not exist"
    if not p.is_dir():
        return f"{root}: archive root is not a directory"
    if not os.access(p, os.R_OK | os.X_OK):
        return f"{root}: archive root is not readable"
    return None


def catalog_problem(catalog: str | Path) -> str | None:
    """Return why the catalogue cannot be written at ``catalog``, or None. An existing
    catalogue must be a writable folder; a new one needs an existing, writable parent
    folder (rockcat creates the catalogue's own folder, never the folders above it)."""
    p = Path(catalog)
    if p.exists():
        if not p.is_dir():
            return f"{catalog}: the catalogue path is not a folder"
        if not os.access(p, os.W_OK | os.X_OK):
            return f"{catalog}: the catalogue folder is not writable"
        return None
    parent = p.absolute().parent
    if not parent.is_dir():
        return f"{catalog}: the catalogue's parent folder {parent} does not exist (create it, or name another catalogue)"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{catalog}: the catalogue's parent folder {parent} is not writable"
    return None


def dask_problem(address: str) -> str | None:
    """Return why the Dask scheduler at ``address`` (``tcp://host:port`` or ``host:port``)
    cannot be reached within ``DASK_CONNECT_TIMEOUT_S``, or None."""
    url = urlparse(address if "://" in address else f"tcp://{address}")
    if url.scheme not in ("tcp", "tls") or not url.hostname or url.port is None:
        return f"{address}: not a Dask scheduler address (tcp://host:port)"
    try:
        with socket.create_connection((url.hostname, url.port), timeout=DASK_CONNECT_TIMEOUT_S):
            return None
    except OSError as e:
        return f"{address}: Dask scheduler not reachable ({e.strerror or e})"


def preflight(roots: list[str], catalog: str, config: str | None, dask_address: str | None) -> PipelineConfig:
    """Check a run's roots, catalogue, configuration and Dask address; return the
    configuration. Raises :class:`RockcatError` with every problem found, in one line."""
    problems = [p for p in (root_problem(r) for r in roots) if p]
    if not roots:
        problems.append("no archive roots given")
    problems += [p for p in (catalog_problem(catalog),) if p]
    try:
        cfg = load_config(config)
    except RockcatError as e:
        problems.append(str(e))
        cfg = None
    if dask_address:
        problems += [p for p in (dask_problem(dask_address),) if p]
    if problems:
        raise RockcatError("; ".join(problems))
    assert cfg is not None
    return cfg
