"""Compact run data: the finished runs of an experiment kept as two small files, not as run directories.

A run directory holds checkpoints, policies and logs (megabytes); what a table
needs of it is its ``summary.json`` and ``trials.jsonl``. :func:`collect` keeps
those for every run of an experiment in one folder:

* ``runs.jsonl``: one line per run, its ``summary.json``;
* ``trials.jsonl.gz``: every trial of every run, each line a ``trials.jsonl``
  record with the run it belongs to under ``"run"`` (see :func:`run_id`).

A run collected again (resumed, or rerun) replaces its earlier rows, so an
experiment's folder grows run by run as its sweeps finish. The gzip stream
carries no timestamp, so the same runs give the same bytes.

Examples:
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> summary = {"env": "cartpole", "scheduler": "ecode", "seed": 0, "settings": "", "budget_steps": 100}
    >>> write_data(folder, [(summary, [{"trial_id": 0, "score": 9.5}])])
    >>> [(s["env"], t) for s, t in load_data(folder)]
    [('cartpole', [{'trial_id': 0, 'score': 9.5}])]
"""

from __future__ import annotations

import gzip
import io
import json
from collections.abc import Iterable, Sequence
from pathlib import Path

__all__ = [
    "JOURNAL_FILE",
    "RUNS_FILE",
    "TRIALS_FILE",
    "best_trial_record",
    "holds_data",
    "load_data",
    "merge_data",
    "read_trials",
    "run_id",
    "trained_after_best",
    "write_data",
]

RUNS_FILE = "runs.jsonl"
#: a run directory's journal, one line per finished trial, which ecode.runner appends to
JOURNAL_FILE = "trials.jsonl"
TRIALS_FILE = "trials.jsonl.gz"
#: what tells runs of an experiment apart
RUN_ID_KEYS = ("env", "scheduler", "seed", "settings", "budget_steps")

Record = tuple[dict, list[dict]]  # (summary, trials)


def run_id(summary: dict) -> list:
    """``[env, scheduler, seed, settings, budget_steps]`` of a run's summary (its row's identity): a missing key
    is None, and missing settings are ``""``.

    Examples:
        >>> run_id({"env": "cartpole", "scheduler": "ecode", "seed": 0, "settings": None, "budget_steps": 100})
        ['cartpole', 'ecode', 0, '', 100]
    """
    identity = [summary.get(key) for key in RUN_ID_KEYS]
    identity[RUN_ID_KEYS.index("settings")] = identity[RUN_ID_KEYS.index("settings")] or ""
    return identity


def best_trial_record(summary: dict, trials: Sequence[dict]) -> dict | None:
    """The trial record of the run's best trial (``summary["best_trial"]``); None if the run has none.

    Examples:
        >>> best_trial_record({"best_trial": 1}, [{"trial_id": 0}, {"trial_id": 1, "config_id": 4}])
        {'trial_id': 1, 'config_id': 4}
    """
    best = summary.get("best_trial")
    return next((t for t in trials if t["trial_id"] == best), None)


def trained_after_best(summary: dict, trials: Sequence[dict]) -> bool:
    """Whether the best trial's design trained again after the best trial, so that the best design's latest
    policy differs from the best trial's (``final_policy`` best against latest).

    Examples:
        >>> trials = [{"trial_id": 0, "config_id": 0}, {"trial_id": 1, "config_id": 1}, {"trial_id": 2, "config_id": 0}]
        >>> trained_after_best({"best_trial": 0}, trials), trained_after_best({"best_trial": 1}, trials)
        (True, False)
    """
    best = best_trial_record(summary, trials)
    return best is not None and any(
        t["config_id"] == best["config_id"] and t["trial_id"] > best["trial_id"] for t in trials
    )


def holds_data(folder: str | Path) -> bool:
    """Whether ``folder`` holds collected run data."""
    return (Path(folder) / RUNS_FILE).exists()


def read_trials(run_dir: str | Path) -> list[dict]:
    """The trials a run directory has finished so far (its ``trials.jsonl``), in the order they ran; none if it
    has no journal yet. A running run's journal is read as far as it is written.

    Examples:
        >>> import tempfile
        >>> run_dir = Path(tempfile.mkdtemp())
        >>> read_trials(run_dir)
        []
        >>> _ = (run_dir / JOURNAL_FILE).write_text('{"trial_id": 0, "score": 9.5}\\n\\n')
        >>> read_trials(run_dir)
        [{'trial_id': 0, 'score': 9.5}]
    """
    journal = Path(run_dir) / JOURNAL_FILE
    if not journal.exists():
        return []
    return [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]


def load_data(folder: str | Path) -> list[Record]:
    """The runs collected in ``folder``: ``(summary, trials)`` each, in the order of ``runs.jsonl``."""
    folder = Path(folder)
    summaries = [json.loads(line) for line in (folder / RUNS_FILE).read_text().splitlines() if line.strip()]
    trials: dict[str, list[dict]] = {}
    path = folder / TRIALS_FILE
    if path.exists():
        with gzip.open(path, "rt") as f:
            for line in f:
                record = json.loads(line)
                trials.setdefault(json.dumps(record.pop("run")), []).append(record)
    return [(summary, trials.get(json.dumps(run_id(summary)), [])) for summary in summaries]


def merge_data(old: Iterable[Record], new: Iterable[Record]) -> list[Record]:
    """``old`` with ``new`` added, a run in both taking its ``new`` record; sorted by run identity."""
    merged = {json.dumps(run_id(summary)): (summary, trials) for summary, trials in old}
    merged.update({json.dumps(run_id(summary)): (summary, trials) for summary, trials in new})
    return [merged[key] for key in sorted(merged, key=_sort_key)]


def write_data(folder: str | Path, records: Sequence[Record]) -> None:
    """Writes ``records`` as ``folder``'s ``runs.jsonl`` and ``trials.jsonl.gz`` (replacing them)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / RUNS_FILE).write_text("".join(json.dumps(summary) + "\n" for summary, _ in records))
    lines = "".join(
        json.dumps({"run": run_id(summary), **trial}) + "\n" for summary, trials in records for trial in trials
    )
    buffer = io.BytesIO()
    with gzip.GzipFile(fileobj=buffer, mode="wb", mtime=0) as f:
        f.write(lines.encode())
    (folder / TRIALS_FILE).write_bytes(buffer.getvalue())


def _sort_key(key: str) -> list:
    env, scheduler, seed, settings, budget = json.loads(key)
    return [env or "", scheduler or "", budget or 0, settings or "", seed if seed is not None else -1]
