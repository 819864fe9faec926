"""The README is a front door and every document the code or the docs point to is in the repository."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("sea_control", "sea_msgs_py", "scripts", "config", "launch", "bench", "test")


def test_readme_is_a_front_door_of_at_most_8_kb_opening_with_the_two_commands() -> None:
    readme = (REPO / "README.md").read_text()
    assert len(readme.encode()) <= 8192, f"README.md is {len(readme.encode())} bytes; depth belongs in docs/"
    first_block = readme.split("```")[1]
    assert "make demo" in first_block and "make test" in first_block, first_block


def test_every_relative_link_of_the_readme_and_docs_resolves() -> None:
    broken = []
    for doc in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", doc.read_text()):
            if "://" not in target and not (doc.parent / target).exists():
                broken.append(f"{doc.relative_to(REPO)} -> {target}")
    assert not broken, broken


#: ``*.md`` names in the code that are not citations: files the code writes.
OUTPUTS = {"report.md"}


def test_every_document_the_code_and_docs_cite_is_in_the_repository() -> None:
    """A cited markdown file, bare or under docs/, must exist here (``doc/...`` paths of other projects
    are theirs)."""
    missing = []
    files = [
        p
        for root in SOURCES
        for p in sorted((REPO / root).rglob("*"))
        if p.suffix in {".py", ".sh", ".yaml", ".xml"}
    ]
    for path in [*files, REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for cited in set(
            re.findall(r"(?<![\w/.-])((?:docs/)?[A-Za-z_0-9]+\.md)\b", path.read_text(errors="replace"))
        ):
            if cited not in OUTPUTS and not ((REPO / cited).exists() or (REPO / "docs" / cited).exists()):
                missing.append(f"{path.relative_to(REPO)} cites {cited}")
    assert not missing, missing
