"""The flow against a real Prefect API: run states and the summary artifact, and the
nightly deployment in deploy/prefect.yaml applied and run through a process worker."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]
REPO = Path(__file__).resolve().parents[1]


def _prefect(args, env, cwd=REPO, timeout=300):
    exe = Path(sys.executable).with_name("prefect")
    return subprocess.run([str(exe), *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_flow_run_and_artifact_are_in_the_api(prefect_api, tmp_path, small_archive):
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import ArtifactFilter, ArtifactFilterKey

    from rockcat.workflows.flow import reprocess

    state = reprocess(roots=[str(small_archive / "archive")], catalog=str(tmp_path / "cat"), workers=0,
                      return_state=True)
    assert state.is_completed()
    summary = state.result()
    assert summary["ok"] == 3

    async def check():
        async with get_client() as client:
            run = await client.read_flow_run(state.state_details.flow_run_id)
            assert run.state.is_completed()
            tasks = await client.read_task_runs()
            names = {t.name.rsplit("-", 1)[0] for t in tasks if t.flow_run_id == run.id}
            assert {"scan", "plan", "process"} <= names
            arts = await client.read_artifacts(artifact_filter=ArtifactFilter(key=ArtifactFilterKey(any_=["rockcat-run-summary"])))
            assert any("scenes ok: **3**" in (a.data or "") for a in arts)

    import asyncio

    asyncio.run(check())


def test_nightly_deployment_applies_and_runs(prefect_api, tmp_path, small_archive):
    env = dict(prefect_api.env)
    r = _prefect(["work-pool", "create", "rockcat-process", "--type", "process"], env)
    assert r.returncode == 0 or "already exists" in r.stdout + r.stderr, r.stdout + r.stderr
    r = _prefect(["--no-prompt", "deploy", "--prefect-file", "deploy/prefect.yaml", "--all"], env)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _prefect(["deployment", "inspect", "rockcat-reprocess/nightly"], env)
    assert r.returncode == 0 and "0 2 * * *" in r.stdout, r.stdout
    cat = tmp_path / "cat"
    params = {"roots": [str(small_archive / "archive")], "catalog": str(cat), "workers": 0}
    r = _prefect(["deployment", "run", "rockcat-reprocess/nightly", "--params", json.dumps(params)], env)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _prefect(["worker", "start", "--pool", "rockcat-process", "--type", "process", "--run-once"], env, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    from rockcat.catalog.query import query

    assert query(cat, "SELECT count(*) FROM scenes WHERE status = 'ok'").column(0)[0].as_py() == 3


def test_nightly_deployment_with_its_placeholder_parameters_fails_preflight_and_writes_nothing(prefect_api):
    from prefect.client.orchestration import get_client

    env = dict(prefect_api.env)
    placeholder = Path("/data/rockcat-catalog")
    existed = placeholder.exists()
    r = _prefect(["work-pool", "create", "rockcat-process", "--type", "process"], env)
    assert r.returncode == 0 or "already exists" in r.stdout + r.stderr, r.stdout + r.stderr
    r = _prefect(["--no-prompt", "deploy", "--prefect-file", "deploy/prefect.yaml", "--all"], env)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _prefect(["deployment", "run", "rockcat-reprocess/nightly"], env)  # the shipped /data/... parameters
    assert r.returncode == 0, r.stdout + r.stderr
    run_id = re.search(r"UUID: ([0-9a-f-]{36})", r.stdout).group(1)
    _prefect(["worker", "start", "--pool", "rockcat-process", "--type", "process", "--run-once"], env, timeout=600)

    import asyncio

    async def read():
        async with get_client() as client:
            return await client.read_flow_run(run_id)

    run = asyncio.run(read())
    assert run.state.is_failed(), run.state
    assert "/data/archives/mer: archive root does not exist" in run.state.message, run.state.message
    assert placeholder.exists() == existed  # nothing created on the worker host
