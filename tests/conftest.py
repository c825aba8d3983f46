"""Shared fixtures: small synthetic archives and paths to the real data."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
REAL_MER = SHARED / "mer"


# A test that runs a flow asks for the server: ``prefect_api``, or the module's
# ``pytestmark = SERVER`` (tests/prefect_server.py). Without it a flow run fails instead
# of quietly starting a temporary server; ``make test-fast`` runs the tests without it.
os.environ["PREFECT_SERVER_EPHEMERAL_ENABLED"] = "false"


@pytest.fixture(scope="session")
def prefect_api(tmp_path_factory):
    """One real Prefect API server on 127.0.0.1 for the whole session: every flow run
    in the tests reports to it (no temporary servers)."""
    from prefect.settings import PREFECT_API_URL, temporary_settings

    from prefect_server import PrefectServer

    home = tmp_path_factory.mktemp("prefect-home")
    server = PrefectServer(home)
    os.environ["PREFECT_API_URL"] = server.url
    os.environ["PREFECT_HOME"] = str(home)
    with temporary_settings(updates={PREFECT_API_URL: server.url}):
        yield server
        from prefect.logging.handlers import APILogHandler

        APILogHandler().flush()  # send queued flow-run logs while the server still runs
    server.stop()


@pytest.fixture(scope="session")
def real_mer() -> Path:
    """The four real Spirit Navcam FFL products (skips when ../shared/data is absent)."""
    if not REAL_MER.is_dir() or not list(REAL_MER.glob("*.IMG")):
        pytest.skip(f"real MER data not found at {REAL_MER} (it ships beside the repository, not in it)")
    return REAL_MER


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The shared real labelled pictures (skips when ../shared/data is absent)."""
    if not (SHARED / "ai4mars" / "labels").is_dir() or not (SHARED / "marsscapes" / "labels").is_dir():
        pytest.skip(f"real labelled pictures not found at {SHARED} (they ship beside the repository, not in it)")
    return SHARED


@pytest.fixture(scope="session")
def small_archive(tmp_path_factory) -> Path:
    """A synthetic archive of 3 rover scenes at 256 x 256 (with truth); read-only use."""
    from rockcat.synth.archive import synth

    out = tmp_path_factory.mktemp("synth")
    synth(out, rover=3, tof=0, seed=5, size=256)
    return out


@pytest.fixture()
def archive_copy(small_archive, tmp_path) -> Path:
    """A private, writable copy of the small archive (tests may damage it)."""
    dst = tmp_path / "copy"
    shutil.copytree(small_archive, dst)
    return dst
