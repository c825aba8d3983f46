"""`rockcat doctor` reports each check on one line and fails on what an operator must fix."""

import subprocess
import sys
from pathlib import Path

from prefect_server import free_port
from prefect_server import SERVER

pytestmark = SERVER


def _doctor(*args):
    exe = Path(sys.executable).with_name("rockcat")
    return subprocess.run([str(exe), "doctor", *args], capture_output=True, text=True, timeout=300)


def test_doctor_passes_on_this_installation(prefect_api, tmp_path, small_archive):
    done = _doctor(str(small_archive / "archive"), "--catalog", str(tmp_path / "cat"))
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert any(ln.startswith("ok   import open3d") for ln in lines)
    assert any(ln.startswith("ok   Prefect API") and prefect_api.url in ln for ln in lines)
    assert not (tmp_path / "cat").exists()  # checked, not created


def test_doctor_names_what_is_wrong(prefect_api, tmp_path):
    done = _doctor(str(tmp_path / "missing"), "--catalog", str(tmp_path / "no" / "cat"),
                   "--dask-address", f"tcp://127.0.0.1:{free_port()}")
    assert done.returncode == 1
    fails = [ln for ln in done.stdout.splitlines() if ln.startswith("FAIL")]
    assert len(fails) == 3, done.stdout
    text = " ".join(fails)
    assert "missing: archive root does not exist" in text and "not reachable" in text and "parent folder" in text
