"""What an unattended run tells its operator: pre-flight refusals that write nothing,
exit status and flow-run state that say how it went, input failures told apart from
infrastructure failures (and only the former remembered)."""

import asyncio
import subprocess
import sys
from pathlib import Path

import pytest

from prefect_server import SERVER, free_port
from rockcat.catalog.query import query

pytestmark = SERVER


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _latest_flow_run():
    """Return the flow run that ended last (scheduled runs of the tests' deployment aside)."""
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import FlowRunFilter, FlowRunFilterState, FlowRunFilterStateType
    from prefect.client.schemas.objects import StateType
    from prefect.client.schemas.sorting import FlowRunSort

    ended = FlowRunFilter(state=FlowRunFilterState(type=FlowRunFilterStateType(
        any_=[StateType.COMPLETED, StateType.FAILED, StateType.CRASHED])))

    async def read():
        async with get_client() as client:
            (run,) = await client.read_flow_runs(flow_run_filter=ended, sort=FlowRunSort.END_TIME_DESC, limit=1)
            return run

    return asyncio.run(read())


def _cli(args):
    """Run ``rockcat ARGS`` as a user would, in its own process (reporting to the tests'
    Prefect server), its output piped; return (exit status, stdout, stderr)."""
    exe = Path(sys.executable).with_name("rockcat")
    done = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600)
    return done.returncode, done.stdout, done.stderr


@pytest.mark.parametrize("problem", ["missing root", "root is a file", "no catalogue parent", "dask unreachable",
                                     "bad config"])
def test_preflight_refuses_in_one_line_and_writes_nothing(problem, tmp_path, small_archive):
    root, cat, extra = str(small_archive / "archive"), tmp_path / "cat", []
    if problem == "missing root":
        root = str(tmp_path / "no-such-archive")
    elif problem == "root is a file":
        (tmp_path / "f.txt").write_text("x")
        root = str(tmp_path / "f.txt")
    elif problem == "no catalogue parent":
        cat = tmp_path / "not" / "here" / "cat"
    elif problem == "dask unreachable":
        extra = ["--dask-address", f"tcp://127.0.0.1:{free_port()}"]
    else:
        (tmp_path / "bad.toml").write_text("[rover.segment]\nno_such_parameter = 1\n")
        extra = ["--config", str(tmp_path / "bad.toml")]
    rc, out, err = _cli(["run", root, "--catalog", str(cat), "--no-progress", *extra])
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rockcat: error: "), err
    assert {"missing root": "does not exist", "root is a file": "not a directory",
            "no catalogue parent": "parent folder", "dask unreachable": "not reachable",
            "bad config": "no_such_parameter"}[problem] in lines[0]
    assert not cat.exists() and not (tmp_path / "not").exists()


def test_empty_root_is_nothing_to_do_and_creates_no_catalogue(tmp_path):
    (tmp_path / "empty").mkdir()
    rc, out, _ = _cli(["run", str(tmp_path / "empty"), "--catalog", str(tmp_path / "cat"), "--no-progress"])
    assert rc == 0
    assert not (tmp_path / "cat").exists()


@pytest.fixture()
def dask_address(tmp_path):
    from dask_cluster import DaskCluster

    cluster = DaskCluster(tmp_path, workers=2)
    yield cluster.address
    cluster.stop()


@pytest.mark.slow
def test_exit_status_and_flow_state_tell_the_truth(tmp_path, archive_copy, dask_address):
    ffls = sorted((archive_copy / "archive").rglob("*FFL*.IMG"))
    cat = str(tmp_path / "cat")
    _truncate(ffls[0])
    on_dask = ["--dask-address", dask_address, "--no-progress"]
    rc, out, _ = _cli(["run", str(archive_copy / "archive"), "--catalog", cat, *on_dask])
    assert rc == 1
    run = _latest_flow_run()
    assert run.state.is_completed() and run.state.message.startswith("partial: 2 scenes ok, 1 failed")
    # piped output is plain text: the failure line whole, with its stage in brackets
    (line,) = [ln for ln in out.splitlines() if ln.startswith("failed ")]
    assert "[scan (mer), input]" in line and ffls[0].name in line

    for f in ffls[1:]:
        _truncate(f)
    rc, out, _ = _cli(["run", str(archive_copy / "archive"), "--catalog", str(tmp_path / "cat2"), *on_dask])
    assert rc == 3
    run = _latest_flow_run()
    assert run.state.is_failed() and run.state.message.startswith("failed: 0 scenes ok, 3 failed")
    rc, out, _ = _cli(["run", str(archive_copy / "archive"), "--catalog", str(tmp_path / "cat2"), *on_dask])
    assert rc == 0  # the same broken inputs again: nothing due, nothing to say


def test_infrastructure_failures_are_recorded_as_such_and_retried_by_the_next_run(tmp_path, small_archive,
                                                                                  monkeypatch):
    import rockcat.process as process
    from rockcat.workflows.engine import RunFailed
    from rockcat.workflows.flow import reprocess

    def out_of_memory(scene, config):
        raise MemoryError("cannot allocate 9 GiB")

    cat = str(tmp_path / "cat")
    monkeypatch.setattr(process, "run_pipeline", out_of_memory)
    with pytest.raises(RunFailed) as failed:
        reprocess(roots=[str(small_archive / "archive")], catalog=cat, workers=0)
    s = failed.value.summary
    assert s["failed"] == 3 and s["infrastructure_failed"] == 3
    assert "the next run retries them" in s["message"]
    rows = query(cat, "SELECT failure_kind, error_type FROM scenes").to_pylist()
    assert rows == [{"failure_kind": "infrastructure", "error_type": "MemoryError"}] * 3
    monkeypatch.undo()
    again = reprocess(roots=[str(small_archive / "archive")], catalog=cat, workers=0)  # no --retry-failed
    assert again["ok"] == 3 and again["skipped"] == 0


def test_scan_output_is_whole_when_piped(small_archive):
    exe = Path(sys.executable).with_name("rockcat")
    done = subprocess.run([str(exe), "scan", str(small_archive / "archive")], capture_output=True, text=True,
                          env={"COLUMNS": "40", "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr
    rows = [ln.split("\t") for ln in done.stdout.splitlines() if not ln.startswith("#")]
    assert rows[0] == ["scene", "kind", "source", "sol", "inputs"]
    assert len(rows) == 4 and all(r[0].startswith("MER2:") and len(r) == 5 for r in rows[1:])


def test_a_temporary_prefect_server_that_cannot_start_is_one_line_and_exit_3(tmp_path, small_archive):
    import os

    env = {k: v for k, v in os.environ.items() if k != "PREFECT_API_URL"}
    env["PREFECT_SERVER_EPHEMERAL_ENABLED"] = "true"  # what a user has (the tests turn it off)
    env["PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS"] = "0"  # as if the machine were too busy
    env["PREFECT_HOME"] = str(tmp_path / "prefect-home")
    exe = Path(sys.executable).with_name("rockcat")
    done = subprocess.run([str(exe), "run", str(small_archive / "archive"), "--catalog", str(tmp_path / "cat"),
                           "--workers", "0", "--no-progress"], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 3
    errors = [ln for ln in done.stderr.splitlines() if ln.startswith("rockcat: error:")]
    assert len(errors) == 1 and "did not start" in errors[0] and "PREFECT_API_URL" in errors[0]
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "cat").exists()


def test_a_rerun_with_nothing_to_do_starts_no_flow_run(tmp_path, small_archive):
    from prefect.client.orchestration import get_client

    async def count():
        async with get_client() as client:
            return len(await client.read_flow_runs(limit=200))

    cat = str(tmp_path / "cat")
    rc, out, err = _cli(["run", str(small_archive / "archive"), "--catalog", cat, "--workers", "0", "--no-progress"])
    assert rc == 0, err
    before = asyncio.run(count())
    rc, out, err = _cli(["run", str(small_archive / "archive"), "--catalog", cat, "--workers", "0", "--no-progress"])
    assert rc == 0 and "nothing to do: 3 scenes unchanged" in out, out + err
    assert asyncio.run(count()) == before  # decided from the labels and the scenes table alone


def test_a_run_on_a_temporary_prefect_server_prints_no_traceback(tmp_path, small_archive):
    import os

    env = {k: v for k, v in os.environ.items() if k != "PREFECT_API_URL"}
    env["PREFECT_SERVER_EPHEMERAL_ENABLED"] = "true"  # what a user has (the tests turn it off)
    env["PREFECT_HOME"] = str(tmp_path / "prefect-home")
    exe = Path(sys.executable).with_name("rockcat")
    done = subprocess.run([str(exe), "run", str(small_archive / "archive"), "--catalog", str(tmp_path / "cat"),
                           "--workers", "0", "--no-progress"], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and "Error flushing" not in done.stderr, done.stderr[-3000:]
