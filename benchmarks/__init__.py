"""Benchmarks: each module is a command (its docstring's ``Usage:`` line); this package holds what they share."""

from __future__ import annotations

import json
from pathlib import Path


def write_result(out: str | None, command: str, rows: list[dict], page: str) -> None:
    """Writes ``<out>.json`` (the command and its rows) and ``<out>.md`` (the page), making their folder; with no
    ``out``, nothing."""
    if not out:
        return
    stem = Path(out)
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_suffix(".json").write_text(json.dumps({"command": command, "rows": rows}, indent=1) + "\n")
    stem.with_suffix(".md").write_text(page)
