"""A third-party stage, installed from its own package, is discovered, chosen in a
configuration file, runs, and its output reaches the catalogue."""

import json

import pytest

from rockcat.plugin import stages
from prefect_server import SERVER

pytestmark = SERVER


def test_third_party_stage_is_discovered():
    if "edge-shape" not in stages():
        pytest.fail("tests/thirdparty_plugin is not installed: run `make test` (it installs it)")
    st = stages()["edge-shape"]
    assert st.slot == "rover/shape" and st.version == "0.2.0"
    assert st.requires == ("rocks", "image8") and "edge_contrast" in st.provides


def test_third_party_stage_output_reaches_the_catalogue(tmp_path, small_archive):
    from rockcat.catalog.query import query
    from rockcat.workflows.flow import reprocess

    cfg = tmp_path / "edge.toml"
    cfg.write_text('[rover.shape]\nplugin = "edge-shape"\nedge_px = 2\n')
    summary = reprocess(roots=[str(small_archive / "archive")], catalog=str(tmp_path / "cat"),
                        config=str(cfg), workers=0)
    assert summary["ok"] == 3 and summary["rocks"] > 0
    t = query(tmp_path / "cat", "SELECT extra, pipeline_hash FROM rocks").to_pylist()
    vals = [json.loads(r["extra"])["edge_contrast"] for r in t]
    assert len(vals) == summary["rocks"] and all(v >= 0 for v in vals) and max(vals) > 0
    pipe = query(tmp_path / "cat", "SELECT pipeline FROM scenes LIMIT 1").column(0)[0].as_py()
    assert '"plugin": "edge-shape"' in pipe and '"edge_px": 2' in pipe
