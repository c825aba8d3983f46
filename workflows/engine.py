"""The execution engine under the Prefect flow: plan, run on Dask, commit.

Orchestration is per scene and cheap: the flow process plans which scenes need work,
submits one plain Dask task per scene (``rockcat.process.process_scene``, which never
touches Prefect, so workers need no Prefect API), and commits each scene's catalogue
part as its future completes, releasing the future at once. Each task carries the
configuration itself, so a lost worker loses only the scenes it held, and those are
resubmitted (``INFRA_RETRIES`` times, after ``INFRA_BACKOFF_S`` x 2^attempt seconds);
a scene that still fails for the infrastructure's sake is recorded as such and retried
by the next run. The catalogue has one writer — this process — holding the catalogue
lock for the whole run; a run with nothing to do does not create or touch it.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from rockcat.catalog.compact import compact_rock_parts, compact_scenes
from rockcat.catalog.store import Catalog, CatalogWriter
from rockcat.config import PipelineConfig
from rockcat.errors import RockcatError
from rockcat.plugin import KIND_PIPELINE, ScanProblem
from rockcat.process import (INFRASTRUCTURE_FAILURE, INPUT_FAILURE, SceneOutcome, process_scene,
                             scene_row)
from rockcat.scene import Scene, hash_files, safe_text

INFRA_RETRIES = 2      # resubmissions of a scene whose worker was lost
INFRA_BACKOFF_S = 1.0  # ... after this many seconds x 2^attempt

#: Exit status of ``rockcat run`` and the flow's outcome (README, "Exit status").
EXIT_OK, EXIT_PARTIAL, EXIT_FAILED = 0, 1, 3


class RunFailed(RockcatError):
    """The run did not do its job: scenes were due and none was catalogued. Carries the
    run summary (``summary``, as :meth:`RunSummary.as_dict`); the message is its one line."""

    def __init__(self, summary: dict[str, Any]):
        self.summary = summary
        super().__init__(summary.get("message") or "run failed")

    def __reduce__(self):
        return RunFailed, (self.summary,)


@dataclass
class Plan:
    """Which scenes a run processes and which it skips (with the reason)."""

    todo: list[Scene] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)  # scene_id -> reason
    problems: list[tuple[Scene, ScanProblem]] = field(default_factory=list)


@dataclass
class RunSummary:
    """Counts and timings of a run (what the Prefect artifact and the CLI table show)."""

    run_id: str
    ok: int = 0
    failed: int = 0
    skipped: int = 0
    rocks: int = 0
    seconds: float = 0.0
    scan_seconds: float = 0.0
    infrastructure_failed: int = 0
    failures: list[dict[str, str]] = field(default_factory=list)
    per_kind: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """Return ``"ok"`` (nothing failed, or nothing to do), ``"partial"`` (some scenes
        failed, some were catalogued) or ``"failed"`` (scenes were due and none was
        catalogued: the run did not do its job)."""
        if self.failed == 0:
            return "ok"
        return "partial" if self.ok > 0 else "failed"

    @property
    def exit_code(self) -> int:
        return {"ok": EXIT_OK, "partial": EXIT_PARTIAL, "failed": EXIT_FAILED}[self.status]

    def message(self) -> str:
        """Return one line saying how the run went (the flow run's state message)."""
        text = f"{self.ok} scenes ok, {self.failed} failed, {self.skipped} skipped"
        if self.infrastructure_failed:
            text += f" ({self.infrastructure_failed} for infrastructure reasons: the next run retries them)"
        return {"ok": "", "partial": "partial: ", "failed": "failed: "}[self.status] + text

    def count(self, kind: str, status: str, rocks: int = 0) -> None:
        k = self.per_kind.setdefault(kind, {"ok": 0, "failed": 0, "skipped": 0, "rocks": 0})
        k[status] += 1
        k["rocks"] += rocks

    def as_dict(self) -> dict[str, Any]:
        return {
            "run_id": self.run_id, "ok": self.ok, "failed": self.failed, "skipped": self.skipped,
            "rocks": self.rocks, "seconds": round(self.seconds, 3), "scan_seconds": round(self.scan_seconds, 3),
            "infrastructure_failed": self.infrastructure_failed, "status": self.status, "exit_code": self.exit_code,
            "message": self.message(), "failures": self.failures, "per_kind": self.per_kind,
        }


def new_run_id() -> str:
    """Return a sortable, unique run id (UTC time plus random suffix)."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + uuid.uuid4().hex[:6]


def problem_scene(p: ScanProblem) -> Scene:
    """Return a placeholder scene for a file a source refused at scan time, named by the
    file's path relative to its scanned root (two bad ``frame_0001.pcd`` in two captures
    are two records)."""
    path = Path(p.path)
    try:
        h = hash_files([path]) if path.is_file() else ""
    except OSError:
        h = ""
    root = Path(p.root) if p.root else path.parent
    try:
        rel = path.relative_to(root).as_posix()
    except ValueError:
        root, rel = path.parent, path.name
    name = os.fsencode(rel).decode("utf-8", "backslashreplace")
    return Scene(scene_id=f"{p.source or 'scan'}:bad:{name}", kind=p.kind, source=p.source or "scan",
                 root=str(root), paths=(name,), input_hash=h, meta={"product_id": Path(name).stem})


def plan(scenes: list[Scene], problems: list[ScanProblem], catalog: Catalog, config: PipelineConfig,
         force: bool = False, retry_failed: bool = False) -> Plan:
    """Decide what to process: a scene whose input hash and pipeline hash are recorded
    as ok is skipped (as is a recorded failure of the input's own, unless
    ``retry_failed``; a failure of the infrastructure is always retried); ``force``
    processes everything."""
    records = catalog.scene_records()
    out = Plan()
    for s in scenes:
        rec = records.get(safe_text(s.scene_id))
        if force or rec is None:
            out.todo.append(s)
            continue
        pipeline = KIND_PIPELINE[s.kind]
        same = rec["input_hash"] == s.input_hash and rec["pipeline_hash"] == config.pipeline_hash(pipeline, s.source)
        if same and rec["status"] == "ok":
            out.skipped[s.scene_id] = "unchanged"
        elif (same and rec["status"] == "failed" and not retry_failed
              and rec.get("failure_kind") != INFRASTRUCTURE_FAILURE):
            out.skipped[s.scene_id] = "failed before (use --retry-failed)"
        else:
            out.todo.append(s)
    for p in problems:
        ps = problem_scene(p)
        rec = records.get(ps.scene_id)
        same = rec is not None and rec["input_hash"] == ps.input_hash and rec["error"] == safe_text(f"{p.path}: {p.problem}")
        if same and not force and not retry_failed:
            out.skipped[ps.scene_id] = "failed before (bad input)"
        else:
            out.problems.append((ps, p))
    return out


def commit(writer: CatalogWriter, outcome: SceneOutcome, config: PipelineConfig,
           previous_run: str | None) -> None:
    """Commit an outcome: ok replaces the scene's rows; a failure keeps the rows already
    catalogued (its record names their run as live) and records the error."""
    s = outcome.scene
    live = writer.run_id if outcome.status == "ok" else previous_run
    partition = {"source_kind": s.kind, "mission": safe_text(str(s.meta.get("mission") or "unknown"))}
    writer.commit(scene_row(outcome, config, live), outcome.rocks, partition)
    if outcome.status == "ok":
        for name, data in outcome.artifacts.items():
            writer.write_artifact(safe_text(s.scene_id), name, data)


def execute(plan_: Plan, catalog: Catalog, config: PipelineConfig, run_id: str, client=None,
            on_outcome: Callable[[SceneOutcome], None] | None = None) -> RunSummary:
    """Run the plan's scenes (on ``client``, a ``distributed.Client``, or in process)
    and commit each as it finishes. Returns the run's summary."""
    summary = RunSummary(run_id)
    t0 = time.perf_counter()
    records = catalog.scene_records()  # nothing is created where no catalogue is
    if plan_.todo or plan_.problems:
        with catalog.writer(run_id) as writer:
            for ps, p in plan_.problems:
                outcome = SceneOutcome(ps, "failed", None, error_type="InputError", error=f"{p.path}: {p.problem}",
                                       error_stage=f"scan ({p.source or 'scan'})", failure_kind=INPUT_FAILURE)
                _finish(writer, outcome, config, records, summary, on_outcome)

            def done(outcome: SceneOutcome) -> None:
                _finish(writer, outcome, config, records, summary, on_outcome)

            if client is None:
                for s in plan_.todo:
                    done(process_scene(s, config, run_id))
            else:
                _run_on_dask(client, plan_.todo, config, run_id, done)
            compact_scenes(catalog)  # the next run (and every query) reads one scenes file
            compact_rock_parts(catalog)  # ... and a few rocks files, not one per scene
    for sid in plan_.skipped:
        summary.skipped += 1
        kind = records.get(sid, {}).get("source_kind") or "unknown"
        summary.count(kind, "skipped")
    summary.seconds = time.perf_counter() - t0
    return summary


def _run_on_dask(client, scenes: list[Scene], config: PipelineConfig, run_id: str,
                 done: Callable[[SceneOutcome], None]) -> None:
    from distributed import as_completed

    if not scenes:
        return

    def submit(s: Scene):
        # the configuration travels with every task (a few kB): nothing a lost worker
        # held is needed by the scenes still to run
        return client.submit(process_scene, s, config, run_id, key=f"scene-{run_id}-{uuid.uuid4().hex[:8]}",
                             pure=False)

    futures = {}
    # largest inputs first (Dask runs tasks in submission order): long scenes start early and
    # short ones fill the last minutes, so no worker idles at the end behind a long scene
    for s in sorted(scenes, key=lambda s: -sum(s.input_stats[0::2])):
        f = submit(s)
        futures[f.key] = (f, s, 0)
    pending = as_completed([f for f, _, _ in futures.values()])
    for fut in pending:
        _, scene, attempt = futures.pop(fut.key)
        try:
            outcome = fut.result()
        except Exception as e:  # KilledWorker, lost connection, cancelled: the infrastructure, not the scene
            if attempt < INFRA_RETRIES:
                time.sleep(INFRA_BACKOFF_S * 2 ** attempt)
                again = submit(scene)
                futures[again.key] = (again, scene, attempt + 1)
                pending.add(again)
                continue
            outcome = SceneOutcome(scene, "failed", None, error_type=type(e).__name__,
                                   error=f"{scene.path(0)}: worker failed {attempt + 1} times: {type(e).__name__}: {e}"[:2000],
                                   error_stage="dask", failure_kind=INFRASTRUCTURE_FAILURE)
        finally:
            fut.release()
        done(outcome)


def _finish(writer: CatalogWriter, outcome: SceneOutcome, config: PipelineConfig, records: dict,
            summary: RunSummary, on_outcome) -> None:
    prev = records.get(safe_text(outcome.scene.scene_id), {})
    previous_run = prev.get("run_id") if prev.get("run_id") else None
    try:
        commit(writer, outcome, config, previous_run)
    except Exception as e:  # a scene whose results cannot be stored fails alone
        import logging

        outcome = SceneOutcome(outcome.scene, "failed", None, error_type=type(e).__name__,
                               error=safe_text(f"{outcome.scene.path(0)}: cannot store results: {type(e).__name__}: {e}")[:2000],
                               error_stage="catalog", failure_kind=INFRASTRUCTURE_FAILURE)
        try:
            commit(writer, outcome, config, previous_run)
        except Exception:
            logging.getLogger("rockcat").exception("cannot record the failure of %s", safe_text(outcome.scene.scene_id))
    if outcome.status == "ok":
        summary.ok += 1
        summary.rocks += outcome.n_rocks
    else:
        summary.failed += 1
        summary.infrastructure_failed += outcome.failure_kind == INFRASTRUCTURE_FAILURE
        summary.failures.append({"scene_id": safe_text(outcome.scene.scene_id), "stage": outcome.error_stage or "",
                                 "kind": outcome.failure_kind or INPUT_FAILURE, "error": outcome.error or ""})
    summary.count(outcome.scene.kind, outcome.status, outcome.n_rocks)
    if on_outcome is not None:
        on_outcome(outcome)


def summary_markdown(summary: RunSummary) -> str:
    """Return the run summary as Markdown (the Prefect artifact's body)."""
    lines = [
        f"# rockcat run {summary.run_id}",
        "",
        f"- outcome: **{summary.status}** ({summary.message()})",
        f"- scenes ok: **{summary.ok}**, failed: **{summary.failed}**, skipped: **{summary.skipped}**",
        f"- rocks catalogued: **{summary.rocks}**",
        f"- processing time: {summary.seconds:.1f} s (scan {summary.scan_seconds:.1f} s)",
        "",
        "| kind | ok | failed | skipped | rocks |",
        "|---|---|---|---|---|",
    ]
    for kind, c in sorted(summary.per_kind.items()):
        lines.append(f"| {kind} | {c['ok']} | {c['failed']} | {c['skipped']} | {c['rocks']} |")
    if summary.failures:
        lines += ["", "## Failures", "", "| scene | stage | kind | error |", "|---|---|---|---|"]
        for f in summary.failures[:200]:
            lines.append(f"| {f['scene_id']} | {f['stage']} | {f['kind']} | {f['error'].replace('|', '/')} |")
    return "\n".join(lines)


def dumps_summary(summary: RunSummary) -> str:
    return json.dumps(summary.as_dict(), indent=2)
