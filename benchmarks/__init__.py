"""Benchmarks: each module is a command (its docstring's ``Usage:`` line); this package holds what they share."""

from __future__ import annotations

import json
from pathlib import Path


def write_result(out: str | Path | None, page: str, data: dict) -> None:
    """Writes ``<out>.json`` (``data``: the command, the rows, whatever else the page is made from) and ``<out>.md``
    (the page), making their folder; with no ``out``, nothing. A ``.json`` or ``.md`` ending of ``out`` is dropped."""
    if not out:
        return
    stem = Path(out)
    if stem.suffix in (".json", ".md"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{stem}.json").write_text(json.dumps(data, indent=1) + "\n")
    Path(f"{stem}.md").write_text(page)
