"""Output shared by the benchmark scripts: print a figure's table and, with ``--markdown``, write it for docs/."""

from __future__ import annotations

from pathlib import Path


def emit_table(text: str, markdown: Path | None) -> None:
    """Print ``text`` (a markdown table with its caption) and write it to ``markdown`` when given."""
    print(text)
    if markdown:
        markdown.parent.mkdir(parents=True, exist_ok=True)
        markdown.write_text(text, encoding="utf-8")

