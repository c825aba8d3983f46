"""The plugin registry survives bad third-party plugins: one that fails to import, one
that is not a plugin, and two plugins with one name each give a warning naming them,
and every other plugin still loads."""

import sys

import pytest

from rockcat import plugin
from prefect_server import SERVER

pytestmark = SERVER


def _distribution(site, name: str, entry_points: str, modules: dict[str, str]) -> None:
    """Write an installed distribution (``NAME.dist-info`` with entry points) and its
    modules into the folder ``site``."""
    info = site / f"{name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(entry_points)
    for mod, text in modules.items():
        (site / f"{mod}.py").write_text(text)


@pytest.fixture()
def bad_plugins(tmp_path, monkeypatch):
    _distribution(tmp_path, "rockcat_broken", "[rockcat.stages]\nbroken = rockcat_broken:STAGE\n"
                                               "notastage = rockcat_broken_ok:NOT_A_STAGE\n",
                  {"rockcat_broken": "raise ImportError('needs libfoo.so.3')\n",
                   "rockcat_broken_ok": "NOT_A_STAGE = 42\n"})
    # a second plugin under the name of a built-in stage
    _distribution(tmp_path, "rockcat_clash", "[rockcat.stages]\nmeanshift = rockcat_clash:STAGE\n",
                  {"rockcat_clash": "from rockcat.plugins.rover.segment import STAGE\n"})
    monkeypatch.syspath_prepend(str(tmp_path))
    plugin.stages.cache_clear()
    yield
    plugin.stages.cache_clear()
    for m in ("rockcat_broken", "rockcat_broken_ok", "rockcat_clash"):
        sys.modules.pop(m, None)


def test_bad_plugins_are_skipped_with_a_warning_each(bad_plugins):
    with pytest.warns(RuntimeWarning) as seen:
        found = plugin.stages()
    text = [str(w.message) for w in seen]
    assert any("broken = rockcat_broken:STAGE (rockcat_broken) failed to load" in t and "libfoo" in t for t in text)
    assert any("notastage" in t and "is not a rockcat Stage" in t for t in text)
    assert any("two rockcat.stages plugins named 'meanshift'" in t and "ignoring meanshift = rockcat_clash:STAGE" in t
               for t in text)
    assert "broken" not in found and "notastage" not in found
    from rockcat.plugins.rover.segment import STAGE as builtin

    assert found["meanshift"] is builtin  # rockcat's own wins the name


def test_the_rest_of_rockcat_works_beside_a_broken_plugin(bad_plugins, tmp_path, small_archive):
    from rockcat.cli import main

    with pytest.warns(RuntimeWarning):
        assert main(["plugins"]) == 0
        assert main(["scan", str(small_archive / "archive")]) == 0
