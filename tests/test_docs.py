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
    from hmmgait.evaluation.tables import SHORT_NAMES, TABLE_COLUMNS
    text = (ROOT / "docs" / "metrics.md").read_text()
    for c in TABLE_COLUMNS:
        assert f"`{c}`" in text, c
    for short in SHORT_NAMES.values():
        assert f"`{short}`" in text, short


def test_default_outputs_are_git_ignored(tmp_path):
    """`demo`'s default folder and the tour's outputs are covered by .gitignore
    (checked by git itself, on a copy of the .gitignore in a fresh repository)."""
    import argparse
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    from hmmgait.commands import demo
    p = argparse.ArgumentParser()
    demo.add_arguments(p)
    out = p.parse_args([]).out
    assert Path(out).parts[0] == "hmmgait-out"
    shutil.copy(ROOT / ".gitignore", tmp_path / ".gitignore")
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    for rel in (f"{out}/report.json", "hmmgait-out/data/s2/frames.avi", "hmmgait-repro/repro.json",
                "hmmgait-demo/report.json", "hmmgait/__pycache__/x.pyc"):
        r = subprocess.run(["git", "-C", str(tmp_path), "check-ignore", "-q", rel])
        assert r.returncode == 0, f"{rel} is not git-ignored"
    r = subprocess.run(["git", "-C", str(tmp_path), "check-ignore", "-q", "hmmgait/cli.py"])
    assert r.returncode == 1
