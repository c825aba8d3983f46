"""Crash safety (SIGKILL mid-run, then resume) and two runs against one catalogue."""

import os
import signal
import subprocess
import sys
import time

import pytest

from rockcat.catalog.query import query
from rockcat.synth.archive import synth

pytestmark = pytest.mark.slow
RC = [sys.executable, "-m", "rockcat.cli"]
VOLATILE = ("run_id", "processed_at")


def _rows(cat):
    cols = [c for c in query(cat, "SELECT * FROM rocks LIMIT 0").column_names if c not in VOLATILE]
    return query(cat, f"SELECT {', '.join(cols)} FROM rocks ORDER BY rock_id").to_pylist()


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    out = tmp_path_factory.mktemp("crash")
    synth(out, rover=8, tof=0, seed=33, size=192)
    return out / "archive"


def _env():
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path, archive):
    ref, cat = tmp_path / "ref", tmp_path / "cat"
    subprocess.run(RC + ["run", str(archive), "--catalog", str(ref), "--workers", "0", "--no-progress"],
                   check=True, capture_output=True, env=_env())
    proc = subprocess.Popen(RC + ["run", str(archive), "--catalog", str(cat), "--workers", "0", "--no-progress"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env())
    t0 = time.time()
    while time.time() - t0 < 300:
        done = list((cat / "scenes").glob("part-*.parquet")) if (cat / "scenes").exists() else []
        if len(done) >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = len(list((cat / "scenes").glob("part-*.parquet")))
    assert 3 <= partial < 8, "the kill must land mid-run"
    # what a reader sees after the crash: only committed scenes, no duplicates
    seen = query(cat, "SELECT rock_id FROM rocks").column(0).to_pylist()
    assert len(seen) == len(set(seen))
    r = subprocess.run(RC + ["run", str(archive), "--catalog", str(cat), "--workers", "0", "--no-progress", "--json"],
                       capture_output=True, text=True, env=_env())
    assert r.returncode == 0, r.stderr
    ids = query(cat, "SELECT rock_id FROM rocks").column(0).to_pylist()
    assert len(ids) == len(set(ids))
    assert _rows(cat) == _rows(ref)
    assert not [p for p in cat.rglob("*") if p.name.endswith(".tmp")]


def test_second_concurrent_run_is_refused_naming_the_holder(tmp_path, archive):
    cat = tmp_path / "cat"
    first = subprocess.Popen(RC + ["run", str(archive), "--catalog", str(cat), "--workers", "0", "--no-progress"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    t0 = time.time()
    while not (cat / ".lock").exists() or not (cat / ".lock").read_text():
        assert time.time() - t0 < 120 and first.poll() is None
        time.sleep(0.05)
    second = subprocess.run(RC + ["run", str(archive), "--catalog", str(cat), "--workers", "0", "--no-progress"],
                            capture_output=True, text=True, env=_env())
    out, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    assert second.returncode == 2
    assert "being written by another run" in second.stderr and f"pid={first.pid}" in second.stderr
    assert query(cat, "SELECT count(*) FROM scenes WHERE status = 'ok'").column(0)[0].as_py() == 8
