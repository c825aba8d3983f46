"""`rockcat report`: the static site of a catalogue, opened in a real headless Chromium
from the file system (no server), clicked through, pictures loaded, the filter used,
no console error; re-written only where scene records changed; pictures drawn on a
real Dask cluster on 127.0.0.1."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from browser import SCREENSHOTS, browser
from rockcat.catalog.report import write_report
from rockcat.catalog.store import Catalog, scene_key
from rockcat.cli import main

pytestmark = pytest.mark.slow


def _process(root: Path, catalog: Path, force_ids: set[str] | None = None) -> None:
    """Catalogue ``root`` in this process (no Prefect: the report is what is tested);
    with ``force_ids``, process those scenes again."""
    from rockcat.config import load_config
    from rockcat.scan import scan_roots
    from rockcat.workflows import engine

    cfg = load_config(None)
    cat = Catalog(catalog)
    res = scan_roots([str(root)], cfg.enabled_sources(), cat.known_hashes())
    scenes = [s for s in res.scenes if s.scene_id in force_ids] if force_ids else res.scenes
    planned = engine.plan(scenes, [] if force_ids else res.problems, cat, cfg, force=bool(force_ids))
    engine.execute(planned, cat, cfg, engine.new_run_id())


@pytest.fixture(scope="module")
def archive(tmp_path_factory) -> Path:
    """Two 256-px rover scenes, one TOF frame and one unreadable TOF frame, catalogued."""
    from rockcat.synth.archive import synth

    out = tmp_path_factory.mktemp("report")
    synth(out, rover=2, tof=1, seed=11, size=256)
    bad = out / "archive" / "tof" / "broken-pit" / "20260101T000000Z"
    bad.mkdir(parents=True)
    (bad / "frame_0000.pcd").write_bytes(b"\x89PNG\r\n\x1a\n" + os.urandom(2000))
    _process(out / "archive", out / "catalog")
    return out


@pytest.fixture(scope="module")
def site(archive) -> Path:
    """The report, pictures drawn on a local Dask cluster of one worker."""
    summary = write_report(archive / "catalog", archive / "site", workers=1)
    assert summary.scenes == 4 and summary.scene_pages_written == 4
    assert summary.pictures == 3 and len(summary.picture_errors) == 1
    (failed, why), = summary.picture_errors.items()
    assert "broken-pit" in failed and "PCD header" in why
    return archive / "site"


def test_the_site_has_every_page_kind_and_nothing_from_the_network(site):
    for rel in ("index.html", "scenes.html", "data/scenes.js", "failures.html", "tof.html", "sfd/index.html",
                "static/report.css", "static/report.js"):
        assert (site / rel).is_file(), rel
    assert len(list((site / "scene").glob("*.html"))) == 4
    assert list((site / "sfd").glob("site-*.html"))  # a page per site
    for page in site.rglob("*.html"):
        text = page.read_text(encoding="utf-8")
        assert not re.search(r"""(src|href)=["']?(https?:)?//""", text), f"{page} loads from the network"
    assert (site / "index.html").stat().st_size < 1_000_000


def test_it_refuses_to_write_inside_the_catalogue(archive, capsys):
    assert main(["report", "--catalog", str(archive / "catalog"), "--out", str(archive / "catalog" / "site")]) == 2
    assert "refused" in capsys.readouterr().err
    assert not (archive / "catalog" / "site").exists()


def _loaded(page) -> None:
    """Wait for the page (after a click or goto) and check that every picture loaded."""
    page.wait_for_load_state("load")
    broken = page.evaluate("Array.from(document.images).filter(i => !i.complete || i.naturalWidth === 0)"
                           ".map(i => i.getAttribute('src'))")
    assert broken == [], f"broken images on {page.url}: {broken}"


def test_a_browser_clicks_from_the_overview_to_a_scene_and_an_sfd_page(site):
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    errors: list[str] = []
    with browser() as b:
        page = b.new_page(viewport={"width": 1280, "height": 900})
        page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
        page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url} ({r.failure}) from {page.url}"))
        page.goto((site / "index.html").as_uri())
        _loaded(page)
        assert "4" in page.inner_text(".cards")
        page.screenshot(path=str(SCREENSHOTS / "report-overview.png"), full_page=True)

        page.click("header.top >> text=Scenes")
        page.wait_for_selector("#scene-table tbody tr")
        assert page.locator("#scene-table tbody tr").count() == 4
        page.select_option("select[name=status]", "failed")  # the filter narrows the list
        assert page.locator("#scene-table tbody tr").count() == 1
        assert page.inner_text("#scene-count") == "1 of 4 scenes"
        page.select_option("select[name=status]", "")
        page.fill("input[name=q]", "MER2")
        assert page.locator("#scene-table tbody tr").count() == 2
        page.screenshot(path=str(SCREENSHOTS / "report-scenes.png"), full_page=True)

        page.locator("#scene-table tbody tr a").first.click()
        _loaded(page)
        assert "/scene/" in page.url
        assert page.locator("figure img").count() == 1
        rows = page.locator("table.sortable tbody tr")
        assert rows.count() > 0
        page.locator("table.sortable th", has_text="diameter").click()  # sorts by diameter, ascending
        cells = page.locator("table.sortable tbody tr td.num[data-v]").all()
        header = [h.inner_text() for h in page.locator("table.sortable thead th").all()]
        col = header.index("diameter")
        values = [float(v) for v in page.evaluate(
            f"Array.from(document.querySelectorAll('table.sortable tbody tr')).map(r => r.cells[{col}]"
            ".getAttribute('data-v')).filter(v => v !== '')")]
        assert cells and values == sorted(values)
        page.screenshot(path=str(SCREENSHOTS / "report-scene.png"), full_page=True)

        page.click("header.top >> text=Size-frequency")
        _loaded(page)
        assert page.locator("figure img").count() == 1
        page.locator("table.sortable a").first.click()
        _loaded(page)
        assert "/sfd/site-" in page.url and page.locator("figure img").count() == 1
        page.screenshot(path=str(SCREENSHOTS / "report-sfd.png"), full_page=True)

        page.click("header.top >> text=Failures")
        _loaded(page)
        assert "broken-pit" in page.inner_text("table") and "PCD" in page.inner_text("table")
        page.screenshot(path=str(SCREENSHOTS / "report-failures.png"), full_page=True)
        page.locator("table a").first.click()
        _loaded(page)
        assert "No picture" in page.inner_text("main")  # the unreadable frame: said, not a broken image

        page.click("header.top >> text=TOF captures")
        _loaded(page)
        page.screenshot(path=str(SCREENSHOTS / "report-tof.png"), full_page=True)
    assert errors == []


def test_a_second_report_rewrites_only_what_changed(archive, site):
    pages = {p.name: p.stat().st_mtime_ns for p in (site / "scene").glob("*.html")}
    again = write_report(archive / "catalog", site, workers=0)
    assert (again.scene_pages_written, again.pictures, again.sfd_pages_written) == (0, 0, 0)
    rover = sorted(json.loads((site / "manifest.json").read_text())["scenes"])[0]
    assert rover.startswith("MER2:")
    _process(archive / "archive", archive / "catalog", force_ids={rover})  # one scene processed again
    third = write_report(archive / "catalog", site, workers=0)
    assert third.scene_pages_written == 1 and third.pictures == 1
    assert third.sfd_pages_written == 2  # that scene's site and the overall figure
    changed = {p.name for p in (site / "scene").glob("*.html") if p.stat().st_mtime_ns != pages[p.name]}
    assert changed == {f"{scene_key(rover)}.html"}
