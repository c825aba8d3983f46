"""The Prefect flow ``rockcat-reprocess``: scan, plan, process on Dask, summarise.

Tasks are per step, not per scene or rock (every Prefect task run costs API calls):
``preflight`` checks the roots, the catalogue's folder, the configuration and the Dask
address before anything is written, ``scan`` reads labels, ``plan`` decides what
changed, ``process`` runs the scenes as plain Dask tasks and commits each catalogue
part as it finishes, and the run ends with a Markdown artifact summarising it. The
flow run ends Completed when every due scene was catalogued (or nothing was due),
Completed with a "partial: ..." message when some failed, and Failed when scenes were
due and none was catalogued (``engine.RunSummary.status``). Set ``PREFECT_API_URL`` to report to a
running Prefect server (its UI then shows the run, the task states and the
artifact); without it Prefect starts one temporary server for the flow process
only — the Dask workers never talk to Prefect.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from prefect import flow, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE
from prefect.states import Completed, Failed

from rockcat.catalog.store import Catalog
from rockcat.config import load_config
from rockcat.scan import scan_roots
from rockcat.workflows import engine
from rockcat.workflows.cluster import dask_client
from rockcat.workflows.preflight import preflight


@task(name="preflight", cache_policy=NO_CACHE)
def preflight_task(roots: list[str], catalog: str, config_path: str | None, dask_address: str | None) -> None:
    """Refuse the run, writing nothing, when a root, the catalogue's folder, the
    configuration or the Dask address is unusable."""
    preflight(roots, catalog, config_path, dask_address)


@task(name="scan", cache_policy=NO_CACHE)
def scan_task(roots: list[str], config_path: str | None, catalog: str, verify: bool):
    """Scan the roots with the enabled sources (labels, and the bytes of inputs whose
    size or modification time differ from what the catalogue recorded; every byte with
    ``verify``)."""
    config = load_config(config_path)
    t0 = time.perf_counter()
    result = scan_roots(roots, config.enabled_sources(), None if verify else Catalog(Path(catalog)).known_hashes())
    return config, result, time.perf_counter() - t0


@task(name="plan", cache_policy=NO_CACHE)
def plan_task(result, catalog: str, config, force: bool, retry_failed: bool) -> engine.Plan:
    """Decide which scenes to process (incremental by input and pipeline hash)."""
    return engine.plan(result.scenes, result.problems, Catalog(Path(catalog)), config, force, retry_failed)


@task(name="process", cache_policy=NO_CACHE)
def process_task(plan: engine.Plan, catalog: str, config, run_id: str, workers: int | None,
                 dask_address: str | None, progress: bool) -> engine.RunSummary:
    """Process the planned scenes on Dask and commit each as it completes."""
    cat = Catalog(Path(catalog))
    if not plan.todo:
        return engine.execute(plan, cat, config, run_id, client=None)
    from rockcat.workflows.progress import ProgressReporter

    with ProgressReporter(len(plan.todo) + len(plan.problems), len(plan.skipped), enabled=progress) as bar:
        if workers == 0 and not dask_address:
            return engine.execute(plan, cat, config, run_id, client=None, on_outcome=bar.update)
        with dask_client(workers, dask_address) as client:
            return engine.execute(plan, cat, config, run_id, client=client, on_outcome=bar.update)


@flow(name="rockcat-reprocess", log_prints=True)
def reprocess(roots: list[str], catalog: str, config: str | None = None, workers: int | None = None,
              dask_address: str | None = None, force: bool = False, retry_failed: bool = False,
              progress: bool = False, verify: bool = False) -> dict[str, Any]:
    """Reprocess archives into a catalogue; return the run summary as a dict (``status``
    ok or partial, ``exit_code`` 0 or 1). A run that catalogued none of the scenes due
    ends Failed and raises :class:`engine.RunFailed`, whose ``summary`` is the same dict.

    ``workers``: LocalCluster worker processes (default: one per core; 0 runs in the
    flow process). ``dask_address``: use a running scheduler instead. ``verify``: hash
    every input's bytes, even those whose size and modification time are unchanged.
    """
    run_id = engine.new_run_id()
    preflight_task(roots, catalog, config, dask_address)
    cfg, result, scan_seconds = scan_task(roots, config, catalog, verify)
    plan = plan_task(result, catalog, cfg, force, retry_failed)
    summary = process_task(plan, catalog, cfg, run_id, workers, dask_address, progress)
    summary.scan_seconds = scan_seconds
    create_markdown_artifact(engine.summary_markdown(summary), key="rockcat-run-summary",
                             description=f"rockcat run {run_id}")
    if summary.status == "failed":
        return Failed(message=summary.message(), data=engine.RunFailed(summary.as_dict()))
    return Completed(message=summary.message() or None, data=summary.as_dict())
