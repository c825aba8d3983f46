"""Plugins load only from installed entry points named in the configuration; nothing
found in an archive is ever imported or executed."""

import sys

import pytest

from rockcat.config import resolve
from rockcat.errors import ConfigError
from rockcat.plugin import stages
from prefect_server import SERVER

pytestmark = SERVER


def test_code_in_an_archive_is_never_run(tmp_path, small_archive, monkeypatch):
    import shutil

    root = tmp_path / "archive"
    shutil.copytree(small_archive / "archive", root)
    marker = tmp_path / "executed"
    payload = f"open({str(marker)!r}, 'w').write('x')\n"
    for name in ("rockcat_evil.py", "conftest.py", "__init__.py", "sitecustomize.py", "plugin.py"):
        (root / name).write_text(payload)
    (root / "evil.pth").write_text(f"import os; {payload}")
    monkeypatch.chdir(root)  # even as the working directory
    from rockcat.workflows.flow import reprocess

    s = reprocess(roots=[str(root)], catalog=str(tmp_path / "cat"), workers=0)
    assert s["ok"] == 3
    assert not marker.exists()
    assert "rockcat_evil" not in sys.modules


def test_a_plugin_name_that_is_not_installed_is_refused():
    assert "rockcat_evil" not in stages()
    with pytest.raises(ConfigError, match="unknown plugin 'rockcat_evil:STAGE'"):
        resolve({"rover": {"shape": {"plugin": "rockcat_evil:STAGE"}}})
