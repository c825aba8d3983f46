"""The README's column tables of `rocks` and `scenes` list the schema's columns, in
order, with the schema's version: the documentation cannot fall behind the catalogue."""

import re
from pathlib import Path

import pytest

from rockcat.catalog.schema import ROCK_COLUMNS, SCENE_COLUMNS, SCHEMA_VERSION

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.parametrize("table, columns", [("rocks", ROCK_COLUMNS), ("scenes", SCENE_COLUMNS)])
def test_readme_lists_every_column(table, columns):
    text = README.read_text(encoding="utf-8")
    m = re.search(r"<details><summary>All columns of <code>%s</code> \(schema version (\d+)\)</summary>(.*?)</details>"
                  % table, text, re.S)
    assert m, f"README has no column table of {table}"
    assert int(m.group(1)) == SCHEMA_VERSION
    listed = re.findall(r"^\| `([a-z0-9_]+)` \|", m.group(2), re.M)
    assert listed == [name for name, _, _ in columns]
