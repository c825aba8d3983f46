"""Writing the report site: which pages are due, the pictures on Dask, the pages.

Incremental by ``manifest.json``: a digest of each scene's record (run, time, status,
rocks, hashes; ``content.digest``) and of each site's scenes. A scene page and its
pictures are rewritten only when its digest changed or a file is missing; a site's
size-frequency page only when one of its scenes changed. The overview, the scene list,
the failures and the TOF pages are small and always rewritten. Memory stays bounded:
scene records and rocks are read ``BATCH`` scenes at a time.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import shutil
import sys
import time
import uuid
from collections import defaultdict
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rockcat.catalog.report import content, html
from rockcat.catalog.store import scene_key
from rockcat.errors import RockcatError

#: bump when what goes into a page changes in code (the templates are hashed as they are):
#: every page is then rewritten
REPORT_VERSION = "1"
BATCH = 200  # scenes whose records and rocks are read at once
STATIC = Path(__file__).parent / "static"


@dataclass
class ReportSummary:
    """What a ``write_report`` call did."""

    out: Path
    scenes: int = 0
    scene_pages_written: int = 0
    scene_pages_unchanged: int = 0
    pictures: int = 0
    picture_errors: dict[str, str] = field(default_factory=dict)  # scene id -> why it has no picture
    sfd_pages_written: int = 0
    seconds: float = 0.0

    @property
    def index(self) -> Path:
        return self.out / "index.html"


def _refuse_inside(catalog: Path, out: Path) -> None:
    cat, dst = catalog.resolve(), out.resolve()
    if dst == cat or dst.is_relative_to(cat):
        raise RockcatError(f"{out}: refused: the report never writes inside the catalogue {catalog}")


def _salt() -> str:
    """Return what every page digest depends on besides its scene: ``REPORT_VERSION``,
    rockcat's version and the templates' text."""
    from rockcat import __version__

    h = hashlib.blake2b(f"{REPORT_VERSION}|{__version__}".encode(), digest_size=8)
    for f in sorted((Path(__file__).parent / "templates").iterdir()) + sorted(STATIC.iterdir()):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def _manifest(out: Path, salt: str) -> dict[str, Any]:
    try:
        m = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"scenes": {}, "groups": {}, "pictures": {}}
    if m.get("version") != salt:
        return {"scenes": {}, "groups": {}, "pictures": {}}
    return m


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` whole (a temporary file renamed over it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def write_report(catalog: str | Path, out: str | Path, workers: int | None = None, address: str | None = None,
                 progress: bool = False) -> ReportSummary:
    """Write (or bring up to date) the report site of ``catalog`` in ``out``; pictures
    are rendered on Dask (a local cluster of ``workers`` processes, or the scheduler at
    ``address``). Return what was written."""
    t0 = time.perf_counter()
    catalog, out = Path(catalog), Path(out)
    _refuse_inside(catalog, out)
    scenes = content.scene_list(catalog)  # raises a one-line error where there is no catalogue
    out.mkdir(parents=True, exist_ok=True)
    summary = ReportSummary(out, scenes=len(scenes))
    salt = _salt()
    old = _manifest(out, salt)
    (out / "static").mkdir(exist_ok=True)
    for f in STATIC.iterdir():
        shutil.copyfile(f, out / "static" / f.name)
    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    env = html.Pages(catalog, now)
    for s in scenes:
        s["key"] = scene_key(s["scene_id"])
        s["digest"] = content.digest(s, salt)
    due = [s for s in scenes if old["scenes"].get(s["scene_id"]) != s["digest"]
           or not (out / "scene" / f"{s['key']}.html").exists()]
    pictures = dict(old.get("pictures", {}))
    _scene_pages(catalog, out, env, due, pictures, summary, workers, address, progress)
    summary.scene_pages_unchanged = len(scenes) - summary.scene_pages_written
    groups = _sfd_pages(catalog, out, env, scenes, old.get("groups", {}), summary)
    _tof_page(catalog, out, env, scenes)
    runs = content.run_history(catalog)
    _write_text(out / "index.html", env.overview(scenes, runs))
    _write_text(out / "scenes.html", env.scene_list())
    _write_text(out / "data" / "scenes.js", html.scene_data(scenes))
    for name, text in env.failures([s for s in scenes if s["status"] == "failed"]):
        _write_text(out / name, text)
    manifest = {"version": salt, "catalog": str(catalog.resolve()), "written": now,
                "scenes": {s["scene_id"]: s["digest"] for s in scenes}, "groups": groups, "pictures": pictures}
    _write_text(out / "manifest.json", json.dumps(manifest, indent=0, sort_keys=True))
    summary.picture_errors = {k: v for k, v in pictures.items() if v}
    summary.seconds = time.perf_counter() - t0
    return summary


def _scene_pages(catalog: Path, out: Path, env: "html.Pages", due: list[dict], pictures: dict[str, str],
                 summary: ReportSummary, workers: int | None, address: str | None, progress: bool) -> None:
    """Render the due scenes' pictures on Dask and write their pages, ``BATCH`` at a time."""
    if not due:
        return
    from rockcat.workflows.cluster import dask_client

    bar = _Bar(len(due), progress)
    local = workers == 0 and not address
    with (contextlib.nullcontext() if local else dask_client(workers, address)) as client, bar:
        for i in range(0, len(due), BATCH):
            batch = due[i:i + BATCH]
            ids = [s["scene_id"] for s in batch]
            details, rocks = content.scene_pages(catalog, ids)
            (out / "pictures").mkdir(exist_ok=True)
            (out / "thumbs").mkdir(exist_ok=True)
            tasks = {}
            for s in batch:
                d = details.get(s["scene_id"]) or {}
                if not d.get("scene_json"):
                    pictures[s["scene_id"]] = "no scene record"
                    continue
                key = s["key"]
                tasks[s["scene_id"]] = (d["scene_json"], rocks.get(s["scene_id"]),
                                        str(out / "pictures" / f"{key}.png"), str(out / "thumbs" / f"{key}.jpg"))
            for sid, err in _render(client, tasks):
                pictures[sid] = err or ""
                summary.pictures += err is None
                bar.advance()
            for s in batch:
                key = s["key"]
                _write_text(out / "scene" / f"{key}.html",
                            env.scene(s, details.get(s["scene_id"]) or {}, rocks.get(s["scene_id"]),
                                      out / "thumbs" / f"{key}.jpg", pictures.get(s["scene_id"])))
                summary.scene_pages_written += 1


def _render(client, tasks: dict[str, tuple]):
    """Yield (scene id, None or why there is no picture) as the pictures of ``tasks``
    (scene id -> ``render``'s arguments) are drawn: on the Dask ``client``, or here
    without one."""
    from rockcat.catalog.report.pictures import render

    if client is None:
        for sid, args in tasks.items():
            yield sid, render(*args)
        return
    from distributed import as_completed

    futures = {client.submit(render, *args, key=f"report-picture-{uuid.uuid4().hex}", pure=False): sid
               for sid, args in tasks.items()}
    for fut in as_completed(list(futures)):
        try:
            err = fut.result()
        except Exception as e:  # noqa: BLE001 - a lost worker costs one picture, not the report
            err = f"{type(e).__name__}: {' '.join(str(e).split())}"[:300]
        yield futures[fut], err


def _group_digest(members: list[dict]) -> str:
    text = "|".join(sorted(m["digest"] for m in members))
    return hashlib.blake2b(text.encode(), digest_size=8).hexdigest()


def _sfd_pages(catalog: Path, out: Path, env: "html.Pages", scenes: list[dict], old: dict[str, str],
               summary: ReportSummary) -> dict[str, str]:
    """Write the size-frequency pages (overall and per site) whose scenes changed;
    return the groups' digests."""
    area = [s for s in scenes if s["status"] == "ok" and s["imaged_area_m2"]]
    sites: dict[tuple, list[dict]] = defaultdict(list)
    for s in area:
        sites[(s["mission"], s["site"])].append(s)
    digests: dict[str, str] = {}
    rows = []
    sfd_dir = out / "sfd"
    sfd_dir.mkdir(exist_ok=True)
    for (mission, site), members in sorted(sites.items(), key=lambda kv: (str(kv[0][0]), kv[0][1] or -1)):
        label = f"{mission or 'no mission'} site {site if site is not None else '(none)'}"
        name = "site-" + scene_key(f"{mission}-{site}")
        digests[name] = _group_digest(members)
        cond = (f"mission = {_sql_text(mission)}" if mission is not None else "mission IS NULL") + (
            f" AND site = {int(site)}" if site is not None else " AND site IS NULL")
        meta, due = _sfd_figure(catalog, sfd_dir, name, cond, label, old.get(name) != digests[name], summary)
        if "error" not in meta:
            if due:
                _write_text(sfd_dir / f"{name}.html", env.sfd_group(label, name, meta, members))
            rows.append({"label": label, "file": f"{name}.html", "scenes": len(members), **meta})
    digests["all"] = _group_digest(area)
    overall, overall_error = None, "no ok rover scene has an imaged area"
    if area:
        meta, _ = _sfd_figure(catalog, sfd_dir, "all", None, "all rover scenes", old.get("all") != digests["all"],
                              summary)
        overall, overall_error = (None, meta["error"]) if "error" in meta else (meta, "")
    _write_text(sfd_dir / "index.html", env.sfd_index(overall, overall_error, rows))
    return digests


def _sql_text(value: object) -> str:
    """Return ``value`` as an SQL string literal."""
    return "'" + str(value).replace("'", "''") + "'"


def _sfd_figure(catalog: Path, sfd_dir: Path, name: str, where: str | None, label: str, changed: bool,
                summary: ReportSummary) -> tuple[dict, bool]:
    """Return the figures of SFD ``name`` (``sfd_facts`` and its caption, or its one-line
    error) and whether they were computed now: when its scenes ``changed`` or it was
    never written, the SFD of the scenes ``where`` selects is computed and its PNG, CSV
    and JSON written; otherwise the JSON written before is read."""
    from rockcat.catalog.sfd import from_catalog
    from rockcat.catalog.sfd_plot import caption, plot

    meta_path = sfd_dir / f"{name}.json"
    if not changed and meta_path.exists():
        return json.loads(meta_path.read_text(encoding="utf-8")), False
    try:
        sfd = from_catalog(catalog, where=where)
    except RockcatError as e:
        meta = {"error": str(e)}
    else:
        plot(sfd, sfd_dir / f"{name}.png", title=f"Size-frequency distribution: {label}")
        sfd.write_csv(sfd_dir / f"{name}.csv")
        meta = html.sfd_facts(sfd) | {"caption": caption(sfd)}
        summary.sfd_pages_written += 1
    _write_text(meta_path, json.dumps(meta))
    return meta, True


def _tof_page(catalog: Path, out: Path, env: "html.Pages", scenes: list[dict]) -> None:
    """Write the TOF captures page (and its figure when there are boulders)."""
    from rockcat.catalog.query import query

    tof = {s["scene_id"]: s for s in scenes if s["source_kind"] == "tof"}
    sizes: dict[str, list[float]] = {}
    extra: dict[str, dict] = {}
    if tof:
        t = query(catalog, "SELECT scene_id, list(diameter_m ORDER BY diameter_m) AS d, max(length_m) AS largest, "
                           "sum(volume_m3) AS volume FROM rocks WHERE source_kind = 'tof' GROUP BY scene_id")
        for r in t.to_pylist():
            sizes[r["scene_id"]] = [v for v in r["d"] if v is not None]
            extra[r["scene_id"]] = r
    figure = bool(sizes) and html.tof_figure(out / "tof.png", tof, sizes)
    _write_text(out / "tof.html", env.tof(tof, sizes, extra, figure))


class _Bar:
    """A rich progress bar of the pictures on stderr (nothing when disabled)."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self._p = total, enabled and sys.stderr.isatty(), None

    def __enter__(self) -> "_Bar":
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._p = Progress(TextColumn("[bold]pictures"), BarColumn(), MofNCompleteColumn(), TextColumn("ETA"),
                               TimeRemainingColumn(), console=Console(file=sys.stderr))
            self._p.start()
            self._task = self._p.add_task("pictures", total=self.total)
        return self

    def advance(self) -> None:
        if self._p is not None:
            self._p.update(self._task, advance=1)

    def __exit__(self, *exc) -> None:
        if self._p is not None:
            self._p.stop()
