"""The reprocessing flow: incremental, config-aware, forced, and isolating failures."""

import os

import pytest

from rockcat.catalog.query import query
from rockcat.workflows.flow import reprocess
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]


def _files(cat):
    return {str(p.relative_to(cat)): os.stat(p).st_mtime_ns for p in cat.rglob("*.parquet")}


def test_rerun_does_no_processing_and_changes_no_file(tmp_path, small_archive):
    cat = tmp_path / "cat"
    first = reprocess(roots=[str(small_archive / "archive")], catalog=str(cat), workers=0)
    assert first["ok"] == 3 and first["skipped"] == 0
    before = _files(cat)
    again = reprocess(roots=[str(small_archive / "archive")], catalog=str(cat), workers=0)
    assert (again["ok"], again["failed"], again["skipped"]) == (0, 0, 3)
    assert _files(cat) == before


def test_changed_config_reprocesses_exactly_the_affected_scenes(tmp_path, small_archive):
    cat = tmp_path / "cat"
    reprocess(roots=[str(small_archive / "archive")], catalog=str(cat), workers=0)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[rover.merge]\nmin_relief_m = 0.08\n")
    changed = reprocess(roots=[str(small_archive / "archive")], catalog=str(cat), config=str(cfg), workers=0)
    assert changed["ok"] == 3
    hashes = query(cat, "SELECT DISTINCT pipeline_hash FROM rocks").column(0).to_pylist()
    assert len(hashes) <= 1
    forced = reprocess(roots=[str(small_archive / "archive")], catalog=str(cat), config=str(cfg), workers=0, force=True)
    assert forced["ok"] == 3 and forced["skipped"] == 0


def test_bad_scene_fails_alone_and_is_recorded(tmp_path, archive_copy):
    ffl = sorted((archive_copy / "archive").rglob("*FFL*.IMG"))[0]
    data = ffl.read_bytes()
    ffl.write_bytes(data[: len(data) // 2])  # truncated product
    cat = tmp_path / "cat"
    s = reprocess(roots=[str(archive_copy / "archive")], catalog=str(cat), workers=0)
    assert s["ok"] == 2 and s["failed"] == 1
    row = query(cat, "SELECT * FROM scenes WHERE status = 'failed'").to_pylist()[0]
    assert ffl.name in row["error"] and "truncated" in row["error"]
    assert row["error_stage"].startswith("scan") and "\n" not in row["error"]
    # unchanged failure is skipped unless asked; fixing the file processes it
    again = reprocess(roots=[str(archive_copy / "archive")], catalog=str(cat), workers=0)
    assert again["skipped"] == 3 and again["failed"] == 0
    ffl.write_bytes(data)
    fixed = reprocess(roots=[str(archive_copy / "archive")], catalog=str(cat), workers=0)
    assert fixed["ok"] == 1
    assert query(cat, "SELECT count(*) FROM scenes WHERE status = 'ok'").column(0)[0].as_py() == 3


def test_stage_failure_names_stage_and_file(tmp_path, archive_copy):
    ffl = sorted((archive_copy / "archive").rglob("*FFL*.IMG"))[0]
    xyl = ffl.with_name(ffl.name.replace("FFL", "XYL"))
    raw = bytearray(xyl.read_bytes())
    # rewrite the XYZ label to claim a different size than the image
    text = raw[:4096].decode("latin-1")
    text = text.replace("LINE_SAMPLES                  = 256", "LINE_SAMPLES                  = 128")
    text = text.replace("LINES                         = 256", "LINES                         = 128")
    raw[:4096] = text.encode("latin-1")
    xyl.write_bytes(bytes(raw))
    cat = tmp_path / "cat"
    s = reprocess(roots=[str(archive_copy / "archive")], catalog=str(cat), workers=0)
    assert s["failed"] == 1 and s["ok"] == 2
    row = query(cat, "SELECT error, error_stage FROM scenes WHERE status='failed'").to_pylist()[0]
    assert xyl.name in row["error"] and "XYZ is 128x128, image is 256x256" in row["error"]
    assert row["error_stage"] == "load (mer)"
