"""The command line: plugin listing, refusal of bad configurations before any work."""

import subprocess
import sys

from rockcat.cli import main
from rockcat.plugin import PIPELINES
from prefect_server import SERVER

pytestmark = SERVER

RC = [sys.executable, "-m", "rockcat.cli"]


def test_plugins_lists_every_slot_of_both_pipelines(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for pipeline, slots in PIPELINES.items():
        for slot in slots:
            assert f"{pipeline}/{slot}" in out
    assert "spatial_radius" in out and "7.0" in out


def test_run_with_unknown_plugin_stops_before_processing(tmp_path, small_archive):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[rover.segment]\nplugin = "edison"\n')
    r = subprocess.run(RC + ["run", str(small_archive / "archive"), "--catalog", str(tmp_path / "cat"),
                             "--config", str(cfg)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "unknown plugin 'edison'" in r.stderr and "valid: meanshift" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "cat").exists()


def test_run_with_wrong_parameter_type_stops(tmp_path, small_archive):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[rover.plane-fit]\nmin_height_m = "2 cm"\n')
    r = subprocess.run(RC + ["run", str(small_archive / "archive"), "--catalog", str(tmp_path / "cat"),
                             "--config", str(cfg)], capture_output=True, text=True)
    assert r.returncode == 2 and "min_height_m='2 cm'" in r.stderr and "expected float" in r.stderr
    assert not (tmp_path / "cat").exists()


def test_scan_lists_scenes(small_archive, capsys):
    assert main(["scan", str(small_archive / "archive")]) == 0
    out = capsys.readouterr().out
    assert "3 scenes" in out and "rover" in out


def test_query_on_missing_catalogue_is_one_line(tmp_path, capsys):
    assert main(["query", "SELECT 1", "--catalog", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rockcat: error:") and "no catalogue here" in err
