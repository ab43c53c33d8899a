"""The repository documents itself: README and docs/ link only to files that
exist in it, and name no file outside it."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve_inside_the_repository(page):
    text = page.read_text()
    for target in LINK.findall(text):
        if re.match(r"[a-z]+://", target):
            continue
        path = (page.parent / target).resolve()
        assert ROOT in path.parents or path == ROOT, f"{page.name} links outside: {target}"
        assert path.exists(), f"{page.name}: broken link {target}"


def test_readme_names_no_file_outside_the_repository():
    text = (ROOT / "README.md").read_text()
    assert "DESIGN.md" not in text and "../shared" not in text


def test_every_doc_page_is_linked_from_the_readme():
    text = (ROOT / "README.md").read_text()
    for page in PAGES[1:]:
        assert f"docs/{page.name}" in text, page.name


def test_metrics_page_defines_every_table_column():
    from hmmgait.commands.evaluate import TABLE_COLUMNS, _SHORT
    text = (ROOT / "docs" / "metrics.md").read_text()
    for c in TABLE_COLUMNS:
        assert f"`{c}`" in text, c
    for short in _SHORT.values():
        assert f"`{short}`" in text, short
