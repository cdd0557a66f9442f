"""Output shared by the benchmark scripts: print a figure's table and, with ``--markdown``, write it for docs/."""

from __future__ import annotations

from pathlib import Path


def emit_table(text: str, markdown: Path | None) -> None:
    """Print ``text`` (a markdown table with its caption) and write it to ``markdown`` when given."""
    print(text)
    if markdown:
        markdown.parent.mkdir(parents=True, exist_ok=True)
        markdown.write_text(text, encoding="utf-8")


def write_readme_block(readme: Path, name: str, text: str) -> None:
    """Replace the README's block between ``<!-- name -->`` and ``<!-- /name -->`` with ``text``."""
    begin, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    content = readme.read_text(encoding="utf-8")
    if begin not in content or end not in content:
        raise SystemExit(f"{readme} has no {begin} ... {end} block")
    head, rest = content.split(begin, 1)
    _, tail = rest.split(end, 1)
    readme.write_text(f"{head}{begin}\n{text.strip()}\n{end}{tail}", encoding="utf-8")
