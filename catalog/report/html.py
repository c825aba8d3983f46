"""The report's pages as HTML text (Jinja2 templates in ``templates/``, autoescaped),
the scene list's data script and the TOF figure."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from rockcat.catalog.report.content import TABLE_COLUMNS
from rockcat.catalog.schema import SCHEMA_VERSION

FAIL_PAGE = 500  # failed scenes per failures page
LIST_PAGE = 100  # scenes per page of the scene list
SIZE_CLASSES_M = np.arange(0.0, 2.01, 0.2)  # the TOF pages' size classes (m); the last is open
_LABELS = {"rock_id": "rock", "range_m": "range", "width_m": "width", "height_m": "height", "diameter_m": "diameter",
           "relief_m": "relief", "length_m": "length", "volume_m3": "volume", "area_px": "px",
           "at_image_border": "at border"}
_TEXT_COLUMNS = {"rock_id", "method", "quality", "at_image_border"}


def _fmt(v: Any, digits: int = 3) -> str:
    """Return a number as short text (``—`` for null or NaN)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "\u2014"
    if isinstance(v, bool):
        return "yes" if v else ""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.{digits}g}" if abs(v) < 1e4 else f"{float(v):,.0f}"
    return str(v)


def _when(v: Any) -> str:
    return v.strftime("%Y-%m-%d %H:%M:%S") if hasattr(v, "strftime") else ("" if v is None else str(v))


def sfd_facts(sfd) -> dict[str, str]:
    """Return an SFD's figures as the pages print them."""
    return {"rocks": str(sfd.diameters_m.size), "area": f"{sfd.area_m2:,.1f}", "summed": f"{sfd.summed_area_m2:,.1f}",
            "k": f"{sfd.k:.3f}" if sfd.k else "\u2014",
            "fit": f"{sfd.d_min:.2g}-{sfd.d_max:.2g} m" if sfd.k else "no fit (under 5 rocks in range)",
            "complete": f"{sfd.completeness_m:.2g} m" if sfd.completeness_m else "\u2014",
            "flagged": str(sfd.flagged), "duplicates": str(sfd.duplicates)}


def scene_data(scenes: list[dict]) -> str:
    """Return the scene list's data script: ``window.ROCKCAT_SCENES = {columns, rows}``
    (a script, not JSON to fetch, so that the page works from the file system)."""
    cols = ["key", "scene_id", "source_kind", "mission", "sol", "site", "status", "n_rocks", "acquired_at",
            "error_stage"]
    rows = [[s["key"], s["scene_id"], s["source_kind"], s["mission"], s["sol"], s["site"], s["status"], s["n_rocks"],
             _when(s["acquired_at"])[:10], s["error_stage"]] for s in scenes]
    text = json.dumps({"columns": cols, "rows": rows}, separators=(",", ":"), default=str)
    return "window.ROCKCAT_SCENES = " + text.replace("</", "<\\/") + ";\n"


def spark(sizes: list[float]) -> str:
    """Return an inline SVG bar chart of boulder counts per ``SIZE_CLASSES_M`` class."""
    edges = np.append(SIZE_CLASSES_M, np.inf)
    counts, _ = np.histogram(np.asarray(sizes, float), bins=edges)
    top = max(int(counts.max()), 1)
    bars = "".join(f'<rect x="{i * 7}" y="{20 - 20 * c / top:.1f}" width="6" height="{20 * c / top:.1f}">'
                   f"<title>{edges[i]:.1f}-{edges[i + 1]:.1f} m: {c}</title></rect>"
                   for i, c in enumerate(counts) if c)
    return f'<svg class="spark" width="{7 * len(counts)}" height="20" role="img" aria-label="size classes">{bars}</svg>'


def tof_figure(path: Path, tof: dict[str, dict], sizes: dict[str, list[float]]) -> bool:
    """Draw the cumulative number of boulders >= size per pile (TOF ``mission``) to
    ``path`` (PNG); return True."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    piles: dict[str, list[float]] = defaultdict(list)
    for sid, d in sizes.items():
        piles[str(tof.get(sid, {}).get("mission"))] += d
    fig = Figure(figsize=(8, 4.2), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for pile, d in sorted(piles.items()):
        d = np.sort(np.asarray(d, float))[::-1]
        ax.step(d, np.arange(1, d.size + 1), where="post", label=f"{pile} ({d.size})")
    ax.set_xlabel("boulder size: second principal dimension (m)")
    ax.set_ylabel("boulders \u2265 size")
    ax.grid(True, color="0.92")
    ax.legend(fontsize=8)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.13, top=0.95)
    fig.savefig(path)
    return True


class Pages:
    """The report's page templates, filled in."""

    def __init__(self, catalog: Path, written: str):
        from jinja2 import Environment, FileSystemLoader, StrictUndefined, select_autoescape

        self.env = Environment(loader=FileSystemLoader(Path(__file__).parent / "templates"),
                               autoescape=select_autoescape(["html"]), undefined=StrictUndefined,
                               trim_blocks=True, lstrip_blocks=True)
        self.common = {"catalog": str(catalog), "catalog_name": catalog.name, "written": written}

    def _page(self, template: str, root: str, title: str, **values) -> str:
        return self.env.get_template(template).render(root=root, title=title, **self.common, **values)

    def overview(self, scenes: list[dict], runs: list) -> str:
        """Return ``index.html``: totals, scenes by mission, kind, sol and site, runs."""
        last = runs[0].run_id if runs else None
        for s in scenes:
            s["skipped"] = last is not None and s["run_id"] != last

        def table(name: str, plural: str, key, link=None) -> dict:
            acc: dict[Any, dict] = {}
            for s in scenes:
                k = key(s)
                a = acc.setdefault(k, {"label": "\u2014" if k is None else k, "scenes": 0, "ok": 0, "failed": 0,
                                       "skipped": 0, "rocks": 0, "area_v": 0.0, "link": link(k) if link else None})
                a["scenes"] += 1
                a["ok" if s["status"] == "ok" else "failed"] += 1
                a["skipped"] += s["skipped"]
                a["rocks"] += s["n_rocks"] or 0
                a["area_v"] += (s["imaged_area_m2"] or 0.0) if s["status"] == "ok" else 0.0
            rows = sorted(acc.values(), key=lambda a: (a["label"] == "\u2014", str(a["label"]).zfill(12)))
            for a in rows:
                a["area"] = f"{a['area_v']:,.1f}" if a["area_v"] else "\u2014"
            return {"name": name, "plural": plural, "rows": rows}

        groups = [table("mission", "missions", lambda s: s["mission"], lambda k: f"scenes.html?mission={k}"),
                  table("source kind", "kinds", lambda s: s["source_kind"], lambda k: f"scenes.html?source_kind={k}"),
                  table("sol", "sols", lambda s: s["sol"]),
                  table("site", "sites", lambda s: None if s["site"] is None else f"{s['mission']} site {s['site']}")]
        ok = [s for s in scenes if s["status"] == "ok"]
        totals = {"scenes": len(scenes), "ok": len(ok), "failed": len(scenes) - len(ok),
                  "skipped": sum(s["skipped"] for s in scenes), "rocks": f"{sum(s['n_rocks'] or 0 for s in ok):,}",
                  "area": f"{sum(s['imaged_area_m2'] or 0.0 for s in ok):,.1f}"}
        run_rows = [{"run_id": r.run_id, "started": _when(r.started), "finished": _when(r.finished),
                     "scenes": r.scenes, "ok": r.ok, "failed": r.failed, "live": r.live,
                     "pipeline_hashes": r.pipeline_hashes} for r in runs]
        return self._page("index.html", "", "Overview", totals=totals, groups=groups, runs=run_rows,
                          last_run=last, schema_version=SCHEMA_VERSION)

    def scene_list(self) -> str:
        """Return ``scenes.html`` (its rows come from ``data/scenes.js``)."""
        return self._page("scenes.html", "", "Scenes", page_size=LIST_PAGE)

    def scene(self, s: dict, d: dict, rocks, thumb: Path, picture_error: str | None) -> str:
        """Return a scene's page: picture, rocks table, record."""
        picture = None
        if picture_error == "" and thumb.exists():
            from PIL import Image

            with Image.open(thumb) as im:
                picture = {"w": im.width, "h": im.height}
        columns, table = [], []
        if rocks is not None and len(rocks):
            present = [c for c in TABLE_COLUMNS if c in rocks.columns and rocks[c].notna().any()
                       and not (c == "at_image_border" and not rocks[c].fillna(False).any())]
            labels = _LABELS | ({"area_px": "points"} if s["source_kind"] == "tof" else {})
            columns = [{"label": labels.get(c, c), "num": c not in _TEXT_COLUMNS} for c in present]
            for r in rocks[present].itertuples(index=False):
                cells = []
                for c, v in zip(present, r):
                    if c == "rock_id":
                        v = str(v).rsplit(":", 1)[-1]
                    raw = "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v
                    cells.append({"text": _fmt(v), "raw": raw})
                table.append(cells)
        timings = sorted(((k, _fmt(v, 3)) for k, v in (d.get("timings") or [])), key=lambda kv: kv[0])
        try:
            pipeline = json.dumps(json.loads(d["pipeline"]), indent=2, sort_keys=True) if d.get("pipeline") else ""
        except ValueError:
            pipeline = d.get("pipeline") or ""
        area = f"{s['imaged_area_m2']:,.2f} m\u00b2" if s.get("imaged_area_m2") else "\u2014"
        s = s | {"acquired_at": _when(s.get("acquired_at")), "processed_at": _when(s.get("processed_at"))}
        return self._page("scene.html", "../", s["scene_id"], s=s, d=d, key=s["key"], picture=picture,
                          picture_error=picture_error, rocks=table, rock_columns=columns, timings=timings,
                          pipeline=pipeline, seconds=_fmt(s.get("seconds")), area=area)

    def sfd_group(self, label: str, name: str, meta: dict, members: list[dict]) -> str:
        """Return a site's size-frequency page."""
        return self._page("sfd_group.html", "../", f"Size-frequency: {label}", label=label, png=f"{name}.png",
                          csv=f"{name}.csv", caption=meta["caption"], sfd=meta,
                          scenes=sorted(members, key=lambda s: s["scene_id"]))

    def sfd_index(self, overall: dict | None, overall_error: str, sites: list[dict]) -> str:
        """Return ``sfd/index.html``: the overall figure and the sites."""
        return self._page("sfd_index.html", "../", "Size-frequency distributions", overall=overall,
                          overall_error=overall_error, sites=sites)

    def tof(self, tof: dict[str, dict], sizes: dict[str, list[float]], extra: dict[str, dict], figure: bool) -> str:
        """Return ``tof.html``: every capture's boulder count and sizes."""
        rows = []
        for sid, s in sorted(tof.items()):
            d, e = sizes.get(sid, []), extra.get(sid, {})
            rows.append({"scene_id": sid, "key": s["key"], "pile": s["mission"] or "\u2014",
                         "acquired": _when(s["acquired_at"]), "n": len(d) if s["status"] == "ok" else s["status"],
                         "largest": _fmt(e.get("largest")), "median": _fmt(float(np.median(d)) if d else None),
                         "volume": _fmt(e.get("volume")), "spark": spark(d) if d else ""})
        return self._page("tof.html", "", "TOF captures", captures=rows, figure=figure)

    def failures(self, failed: list[dict]) -> list[tuple[str, str]]:
        """Return the failures pages as (file name, HTML), ``FAIL_PAGE`` scenes each."""
        pages = max(1, math.ceil(len(failed) / FAIL_PAGE))
        name = lambda i: "failures.html" if i == 1 else f"failures-{i}.html"  # noqa: E731
        out = []
        for i in range(1, pages + 1):
            chunk = failed[(i - 1) * FAIL_PAGE:i * FAIL_PAGE]
            out.append((name(i), self._page("failures.html", "", f"Failures ({len(failed)})", failures=chunk,
                                            page=i, pages=pages, prev=name(i - 1), next=name(i + 1))))
        return out
