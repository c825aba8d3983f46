"""Running one scene through its pipeline: load, stages, catalogue rows.

This is what a Dask worker executes; it never talks to Prefect.
"""

from __future__ import annotations

import json
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

import pyarrow as pa
import xarray as xr

from rockcat.catalog.coverage import COVERAGE_CELL_M, GroundCoverage, cell_runs, ground_coverage, run_bands
from rockcat.config import PipelineConfig
from rockcat.errors import InputError, RockcatError
from rockcat.plugin import KIND_PIPELINE, notes_of, sources
from rockcat.scene import Scene, safe_text

#: Errors worth a retry: the file system or network hiccupped, not the data.
TRANSIENT = (TimeoutError, ConnectionError, BlockingIOError, InterruptedError)
#: Failures that are not the input's fault: the machine ran out of memory, storage or
#: network hiccupped past its retries. Recorded as ``failure_kind = "infrastructure"`` and
#: retried by the next run; every other failure is the input's (``"input"``).
INFRASTRUCTURE = (MemoryError,) + TRANSIENT
INPUT_FAILURE = "input"
INFRASTRUCTURE_FAILURE = "infrastructure"


@dataclass
class SceneOutcome:
    """What processing one scene produced: its record and (when ok) its rocks."""

    scene: Scene
    status: str
    rocks: pa.Table | None
    error_type: str | None = None
    error: str | None = None
    error_stage: str | None = None
    failure_kind: str | None = None  # INPUT_FAILURE or INFRASTRUCTURE_FAILURE when failed
    timings: dict[str, float] = field(default_factory=dict)
    image_only: bool | None = None
    site_frame: str | None = None
    coverage: GroundCoverage = field(default_factory=GroundCoverage)
    notes: list[str] = field(default_factory=list)
    processed_at: datetime = field(default_factory=lambda: datetime.now(timezone.utc))
    traceback: str | None = None
    artifacts: dict[str, bytes] = field(default_factory=dict)  # e.g. the labelled cloud (PLY)

    @property
    def n_rocks(self) -> int:
        return 0 if self.rocks is None else self.rocks.num_rows


def run_pipeline(scene: Scene, config: PipelineConfig) -> tuple[xr.Dataset, dict[str, float]]:
    """Load ``scene`` and run every stage; return the final state and seconds per stage.

    Raises the first error, annotated with ``rockcat_stage`` naming the slot.
    """
    pipeline = KIND_PIPELINE[scene.kind]
    if pipeline not in config.pipelines:
        raise RockcatError(f"no installed plugins for the {pipeline} pipeline slots {list(config.missing)}")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    try:
        state = sources()[scene.source].load(scene)
    except Exception as e:
        e.rockcat_stage = f"load ({scene.source})"  # type: ignore[attr-defined]
        raise
    timings["load"] = time.perf_counter() - t0
    for rs in config.pipelines[pipeline]:
        t0 = time.perf_counter()
        try:
            state = rs.stage.run(state, rs.params)
        except Exception as e:
            e.rockcat_stage = f"{rs.slot} ({rs.stage.name})"  # type: ignore[attr-defined]
            raise
        timings[rs.slot.split("/", 1)[1]] = time.perf_counter() - t0
    return state, timings


def process_scene(scene: Scene, config: PipelineConfig, run_id: str, retries: int = 2) -> SceneOutcome:
    """Process one scene; never raises for a bad scene (the outcome records the error)."""
    from rockcat.catalog.rows import is_image_only, rocks_table

    t_start = time.perf_counter()
    for attempt in range(retries + 1):
        try:
            state, timings = run_pipeline(scene, config)
            t0 = time.perf_counter()
            pipeline = KIND_PIPELINE[scene.kind]
            table = rocks_table(state, scene, config.pipeline_hash(pipeline, scene.source), run_id)
            timings["catalog"] = time.perf_counter() - t0
            timings["total"] = time.perf_counter() - t_start
            artifacts = {}
            if "point_label" in state:
                from rockcat.catalog.ply import labelled_ply

                artifacts["cloud.ply"] = labelled_ply(state)
            return SceneOutcome(scene, "ok", table, timings=timings, image_only=is_image_only(state, scene),
                                site_frame=state.attrs.get("site_frame"), coverage=ground_coverage(state),
                                notes=notes_of(state), artifacts=artifacts)
        except TRANSIENT:
            if attempt < retries:
                time.sleep(0.5 * (attempt + 1))
                continue
            return _failed(scene, t_start)
        except Exception:  # one bad scene never stops a run
            return _failed(scene, t_start)
    raise AssertionError("unreachable")


def _failed(scene: Scene, t_start: float) -> SceneOutcome:
    import sys

    e = sys.exc_info()[1]
    assert e is not None
    stage = getattr(e, "rockcat_stage", None)
    if isinstance(e, InputError):
        msg = str(e)
    else:
        msg = f"{scene.path(0)}: {type(e).__name__}: {e}"
    msg = safe_text(msg)
    msg = " ".join(msg.split())[:2000]
    kind = INFRASTRUCTURE_FAILURE if isinstance(e, INFRASTRUCTURE) else INPUT_FAILURE
    return SceneOutcome(scene, "failed", None, error_type=type(e).__name__, error=msg, error_stage=stage,
                        failure_kind=kind, timings={"total": time.perf_counter() - t_start},
                        traceback=traceback.format_exc())


def _meta_text(scene: Scene, key: str) -> str | None:
    """Return a label value of the scene as catalogue text, or None."""
    v = scene.meta.get(key)
    return None if v is None else safe_text(str(v))


def scene_row(outcome: SceneOutcome, config: PipelineConfig, live_run_id: str | None) -> dict[str, Any]:
    """Return the ``scenes`` record of an outcome (``SCENES_SCHEMA``)."""
    from rockcat.catalog.rows import parse_time

    s = outcome.scene
    cov = outcome.coverage
    runs = cell_runs(cov.cells, cov.cell_bands) if cov.cells is not None else None
    bands = run_bands(cov.cells, cov.cell_bands, runs[0]) if runs is not None and cov.cell_bands is not None else None
    pipeline = KIND_PIPELINE[s.kind]
    return {
        "scene_id": safe_text(s.scene_id),
        "source_kind": s.kind,
        "source": s.source,
        "root": safe_text(s.root),
        "source_paths": [safe_text(p) for p in s.paths],
        "product_id": _meta_text(s, "product_id"),
        "mission": _meta_text(s, "mission"),
        "sol": s.meta.get("sol"),
        "instrument": _meta_text(s, "instrument"),
        "site": s.meta.get("site"),
        "drive": s.meta.get("drive"),
        "acquired_at": parse_time(s.meta.get("acquired_at")),
        "input_hash": s.input_hash,
        "input_stats": list(s.input_stats) or None,
        "pipeline_hash": config.pipeline_hash(pipeline, s.source),
        "pipeline": json.dumps(config.describe(pipeline, s.source), sort_keys=True, default=str),
        "status": outcome.status,
        "error_type": outcome.error_type,
        "error": safe_text(outcome.error) if outcome.error else None,
        "error_stage": outcome.error_stage,
        "failure_kind": outcome.failure_kind,
        "image_only": outcome.image_only,
        "n_rocks": outcome.n_rocks,
        "notes": [safe_text(n) for n in outcome.notes] or None,
        "imaged_area_m2": cov.area_m2,
        "area_by_range_m2": cov.area_by_range_m2.tolist() if cov.area_by_range_m2 is not None else None,
        "site_frame": outcome.site_frame,
        "coverage_cell_m": COVERAGE_CELL_M if runs is not None else None,
        "coverage_starts": runs[0].tolist() if runs is not None else None,
        "coverage_lengths": runs[1].tolist() if runs is not None else None,
        "coverage_bands": bands.tolist() if bands is not None else None,
        "timings": list(outcome.timings.items()),
        "seconds": outcome.timings.get("total"),
        "run_id": live_run_id,
        "processed_at": outcome.processed_at,
        "scene_json": s.to_json(),
    }
