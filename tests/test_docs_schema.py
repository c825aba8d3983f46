"""The documentation cannot fall behind the code: the column tables of `rocks` and
`scenes` in docs/catalogue.md are the ones generated from the schema, and the README
(a user's front door, at most 200 lines) links every page under docs/."""

import re
from pathlib import Path

import pytest

from rockcat.catalog.schema import columns_markdown

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("table", ["rocks", "scenes"])
def test_catalogue_doc_holds_the_generated_column_table(table):
    text = (REPO / "docs" / "catalogue.md").read_text(encoding="utf-8")
    assert columns_markdown(table) in text, (
        f"docs/catalogue.md's {table} columns differ from catalog/schema.py: paste the output of "
        "`python -m rockcat.catalog.schema`")


def test_readme_is_short_and_links_every_doc_page():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    linked = set(re.findall(r"\]\((docs/[a-z_]+\.md)", readme))
    pages = {f"docs/{p.name}" for p in (REPO / "docs").glob("*.md")}
    assert pages <= linked, f"not linked from the README: {sorted(pages - linked)}"
