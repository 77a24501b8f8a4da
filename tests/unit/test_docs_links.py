"""Every relative link of the Markdown pages points at a file or folder of the checkout."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PAGES = [
    ROOT / "README.md",
    ROOT / "CHANGELOG.md",
    *sorted((ROOT / "docs").rglob("*.md")),
    *sorted((ROOT / "models").rglob("*.md")),
]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
"""An inline link ``[text](target "title")``."""
FENCE = re.compile(r"```.*?```", re.S)


def relative_links(page: Path) -> list[str]:
    """The link targets of ``page`` outside code blocks that are neither URLs nor anchors."""
    text = FENCE.sub("", page.read_text())
    targets = [m.group(1) for m in LINK.finditer(text)]
    return [t for t in targets if not re.match(r"[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")]


def test_every_relative_link_resolves() -> None:
    broken = [
        f"{page.relative_to(ROOT)}: {target}"
        for page in PAGES
        for target in relative_links(page)
        if not (page.parent / target.split("#")[0]).exists()
    ]
    assert broken == []


def test_the_link_reader_finds_links_and_skips_urls_and_code(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "[a](notes/a.md) [b](https://example.org) [c](#top) [d](b.md#part)\n"
        "```\n[e](in_code.md)\n```\n"
    )
    assert relative_links(page) == ["notes/a.md", "b.md#part"]
