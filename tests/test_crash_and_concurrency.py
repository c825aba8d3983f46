"""Crash safety (SIGKILL mid-run, then resume) and two runs against one catalogue."""

import os
import signal
import subprocess
import sys
import time

import pytest

from rockcat.catalog.query import query
from rockcat.synth.archive import synth
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]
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


HOLD = """
import sys
from rockcat.catalog.store import Catalog
with Catalog(sys.argv[1]).writer("holder-run"):
    print("held", flush=True)
    sys.stdin.read()  # hold the run lock until the test closes stdin
"""


def test_second_concurrent_run_is_refused_naming_the_holder(tmp_path, archive):
    # the holder takes the catalogue's run lock exactly as a run does (Catalog.writer)
    # and keeps it until told: a real run of a small archive can finish before a
    # second process has even started, which made this a race
    cat = tmp_path / "cat"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(cat)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=_env())
    assert holder.stdout.readline().strip() == "held"
    try:
        second = subprocess.run(RC + ["run", str(archive), "--catalog", str(cat), "--workers", "0", "--no-progress"],
                                capture_output=True, text=True, env=_env())
        assert second.returncode == 2
        assert "being written by another run" in second.stderr and f"pid={holder.pid}" in second.stderr
        assert "run=holder-run" in second.stderr
    finally:
        holder.stdin.close()
        holder.wait(60)
    # once the holder is gone the same command runs, and the refused attempt left no trace
    again = subprocess.run(RC + ["run", str(archive), "--catalog", str(cat), "--workers", "0", "--no-progress"],
                           capture_output=True, text=True, env=_env())
    assert again.returncode == 0, again.stderr
    assert query(cat, "SELECT count(*) FROM scenes WHERE status = 'ok'").column(0)[0].as_py() == 8
