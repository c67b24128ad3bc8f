"""``python -m ecode.report <run or sweep dirs>``: the paper's tables (and plots) from finished runs.

Reads every ``summary.json`` (and its ``trials.jsonl``) under the given
directories and writes a markdown report:

* **Table 2** shape: final return, mean ± standard error over seeds, per env ×
  scheduler, with the number of seeds and the budget, and the paper's numbers;
* **Welch's t-test** of ECoDe against each baseline per env, and of HyperBand against
  RandomSearch (two-sided p-values);
* **Table 3** shape: CartPole's best pole length per budget (710K, 2.13M, 2.84M);
* **Table 4** shape: wall time per run, beside the paper's 64-core run times;
* **designs**: each env's found designs, parameter by parameter (median and range
  over seeds of each scheduler's best design, and its ratio to the env's default);
* with ``--plots DIR``: PNG figures (best-so-far score against env steps per
  scheduler, one run's bracket/rung diagram, design parameters against score,
  the score of each trial over the search, the final policy's training curve).

Example::

    python -m ecode.train -m env=cartpole scheduler=random_search,hyperband,ecode seed=range(0,3)
    python -m ecode.report multirun/ --out report.md --plots figures/
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import statistics
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ecode.rundata import holds_data, load_data, merge_data, read_trials, write_data

__all__ = [
    "PAPER_FINAL_RETURN",
    "TABLES",
    "Run",
    "collect",
    "find_runs",
    "headline_table",
    "iqm_with_ci",
    "main",
    "paper_normalized",
    "report",
    "welch_p_value",
    "write_markdown",
]

SCHEDULERS = ("random_search", "hyperband", "transform2act", "nlimb", "coadaptation", "ecode")
LABELS = {
    "random_search": "RandomSearch",
    "hyperband": "HyperBand",
    "transform2act": "Transform2Act-style",
    "nlimb": "nLimb",
    "coadaptation": "Coadaptation",
    "ecode": "ECoDe",
}
ENVS = (
    "cartpole",
    "acrobot",
    "hopper",
    "walker2d",
    "ant",
    "humanoid",
    "ant_broken",
    "max_humanoid",
    "half_cheetah",
    "swimmer",
)
#: the paper's Table 2: final return, mean ± standard error over 10 seeds
PAPER_FINAL_RETURN = {
    "random_search": {
        "cartpole": (328.4, 4.7),
        "acrobot": (-434.6, 2.9),
        "hopper": (587.1, 21.2),
        "walker2d": (138.3, 3.7),
        "ant": (-1183.1, 22.1),
        "humanoid": (774.1, 28.8),
    },
    "hyperband": {
        "cartpole": (432.3, 9.1),
        "acrobot": (-33.2, 7.6),
        "hopper": (823.8, 28.4),
        "walker2d": (428.7, 4.1),
        "ant": (-33.4, 2.7),
        "humanoid": (856.8, 18.8),
    },
    "transform2act": {"hopper": (545.1, 2.8), "walker2d": (614.1, 4.3), "ant": (533.3, 9.3), "humanoid": (613.2, 8.1)},
    "nlimb": {"hopper": (967.3, 5.4), "walker2d": (1344.5, 6.6), "ant": (691.9, 5.7), "humanoid": (645.5, 3.2)},
    "coadaptation": {
        "cartpole": (444.4, 5.9),
        "acrobot": (-29.5, 2.8),
        "hopper": (867.5, 71.4),
        "walker2d": (1568.9, 198.3),
        "ant": (1018.3, 203.9),
        "humanoid": (819.4, 26.9),
    },
    "ecode": {
        "cartpole": (464.1, 7.9),
        "acrobot": (-12.9, 2.4),
        "hopper": (1089.4, 7.1),
        "walker2d": (3297.4, 179.6),
        "ant": (3419.1, 128.2),
        "humanoid": (4110.3, 179.5),
    },
}
#: the paper's Table 3: CartPole pole length (mean ± SE) per budget
PAPER_POLE_LENGTH = {
    "random_search": {710_000: (1.51, 0.1), 2_130_000: (1.55, 0.1), 2_840_000: (1.86, 0.1)},
    "hyperband": {710_000: (1.11, 0.2), 2_130_000: (1.17, 0.1), 2_840_000: (1.11, 0.2)},
    "ecode": {710_000: (1.45, 0.1), 2_130_000: (1.5, 0.1), 2_840_000: (1.34, 0.1)},
}
#: the paper's Table 4: ECoDe run time on 64 cores, hours
PAPER_HOURS = {
    "cartpole": 35 / 60,
    "acrobot": 45 / 60,
    "hopper": 1.5,
    "walker2d": 1.5,
    "ant": 6.75,
    "humanoid": 8.5,
    "max_humanoid": 9.0,
}


@dataclass
class Run:
    """One finished run: its directory, ``summary.json`` and ``trials.jsonl``."""

    path: Path
    summary: dict
    trials: list[dict] = field(default_factory=list)

    #: the run's scheduler column: its scheduler, or ``scheduler [settings]`` where runs of one env, scheduler and
    #: budget were made with different settings (see :func:`find_runs`)
    label: str | None = None

    @property
    def settings(self) -> str:
        """The run's non-default settings (its directory's ``override_dirname``), less the budget (its own column)."""
        return ",".join(
            p for p in (self.summary.get("settings") or "").split(",") if p and not p.startswith("budget.total_steps=")
        )

    @property
    def key(self) -> tuple[str, str, int]:
        """``(env, scheduler column, budget)``: what the report groups by."""
        return self.summary["env"], self.label or self.summary["scheduler"], int(self.summary["budget_steps"])


def _runs_under(dirs: Iterable[str | Path]) -> list[Run]:
    """The runs under ``dirs``, unsorted and unlabelled; none if nothing under them has finished yet."""
    runs = []
    for root in dirs:
        root = Path(root)
        if not root.exists():
            raise ValueError(f"{root} does not exist: give run or sweep directories, or folders of collected runs")
        if holds_data(root):  # an experiment's compact data (see ecode.rundata)
            runs += [Run(root, summary, trials) for summary, trials in load_data(root)]
            continue
        for summary_path in sorted(root.rglob("summary.json")):
            summary = json.loads(summary_path.read_text())
            runs.append(Run(summary_path.parent, summary, read_trials(summary_path.parent)))
    return runs


def find_runs(dirs: Iterable[str | Path]) -> list[Run]:
    """Every run under ``dirs`` (a directory with ``summary.json``, or a folder of :mod:`ecode.rundata`'s
    collected runs), sorted by env, scheduler, budget, seed."""
    runs = _runs_under(dirs)
    if not runs:
        raise ValueError(f"no summary.json under {', '.join(map(str, dirs))}: no finished runs to report")
    settings: dict[tuple[str, str, int], set[str]] = {}
    for run in runs:
        settings.setdefault(run.key, set()).add(run.settings)
    for run in runs:  # runs of other settings are not pooled: each setting gets its own column
        if len(settings[run.key]) > 1 and run.settings:
            run.label = f"{run.summary['scheduler']} [{run.settings}]"
    order = {name: i for i, name in enumerate(SCHEDULERS)}
    return sorted(runs, key=lambda r: (*_env_order(r.key[0]), order.get(r.key[1], 99), r.key[2], r.summary["seed"]))


def _env_order(env: str) -> tuple[int, str]:
    return (ENVS.index(env) if env in ENVS else len(ENVS), env)


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (0 for a single value)."""
    mean = statistics.fmean(values)
    se = statistics.stdev(values) / math.sqrt(len(values)) if len(values) > 1 else 0.0
    return mean, se


def welch_p_value(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Two-sided p-value of Welch's t-test (unequal variances); None with fewer than 2 values a side.

    Examples:
        >>> round(welch_p_value([1.0, 2.0, 3.0, 4.0], [3.0, 4.0, 5.0, 6.0]), 3)
        0.071
    """
    if len(a) < 2 or len(b) < 2:
        return None
    from scipy import stats

    if statistics.pvariance(a) == 0 and statistics.pvariance(b) == 0:
        return 1.0 if statistics.fmean(a) == statistics.fmean(b) else 0.0
    return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def _budget(steps: int) -> str:
    return f"{steps / 1e6:.2f}M" if steps >= 100_000 else f"{steps:,}"


def _fmt(mean_and_se: tuple[float, float] | None, digits: int = 1) -> str:
    if mean_and_se is None:
        return "–"
    mean, se = mean_and_se
    return f"{mean:.{digits}f} ± {se:.{digits}f}"


def _fmt_values(values: Sequence[float], digits: int = 1) -> str:
    """Mean ± standard error of ``values``; a single value stands alone, since one seed has no standard error."""
    if len(values) == 1:
        return f"{values[0]:.{digits}f}"
    return _fmt(mean_se(values), digits)


def _finals(runs: list[Run]) -> list[float]:
    return [r.summary["final_return_mean"] for r in runs if r.summary.get("final_return_mean") is not None]


def _group(runs: list[Run]) -> dict[tuple[str, str, int], list[Run]]:
    groups: dict[tuple[str, str, int], list[Run]] = {}
    for run in runs:
        groups.setdefault(run.key, []).append(run)
    return groups


#: the report's parts: Table 2 (with its tests, the paper's order and the aggregate), Table 3, Table 4, and the
#: found designs
TABLES = ("table2", "table3", "table4", "designs")
BOOTSTRAP_SAMPLES = 2000


#: what each ``final_policy`` plays, for the report's first paragraph
FINAL_POLICY_TEXT = {
    "latest": "the best design's policy when its last trial ended",
    "best": "the policy when the best trial ended, the same as `latest` where the best design did not train again",
    "last": "the policy at the end of the search",
}


def final_policy_counts(runs: list[Run]) -> str:
    """How many runs used each ``final_policy``, and what it plays.

    Examples:
        >>> final_policy_counts([Run(Path("."), {"final_policy": "latest"})] * 2)
        "`latest` for 2 runs: the best design's policy when its last trial ended"
    """
    counts: dict[str, int] = {}
    for run in runs:
        name = run.summary.get("final_policy", "best")
        counts[name] = counts.get(name, 0) + 1
    return "; ".join(
        f"`{name}` for {n} run{'s' if n > 1 else ''}: {FINAL_POLICY_TEXT.get(name, name)}"
        for name, n in sorted(counts.items(), key=lambda item: -item[1])
    )


#: the paper's table each part sets its numbers beside
PAPER_TABLE_OF_PART = {"table2": "Table 2 (10 seeds)", "table3": "Table 3 (10 seeds)", "table4": "Table 4 (64 cores)"}


def paper_sources(tables: Sequence[str]) -> str:
    """The sentence naming the paper's tables that the parts in ``tables`` compare against ("" for none).

    Examples:
        >>> paper_sources(["table3"])
        " Paper: the ECoDe paper's Table 3 (10 seeds)."
        >>> paper_sources(["table2", "table4"])
        " Paper: the ECoDe paper's Table 2 (10 seeds) and Table 4 (64 cores)."
        >>> paper_sources(["designs"])
        ''
    """
    named = [PAPER_TABLE_OF_PART[part] for part in PAPER_TABLE_OF_PART if part in tables]
    return f" Paper: the ECoDe paper's {' and '.join(named)}." if named else ""


def report(runs: list[Run], tables: Sequence[str] = TABLES, title: str = "ecode results", note: str = "") -> str:
    """The markdown report of ``runs``: the parts of :data:`TABLES` named in ``tables``, under ``title`` and a
    ``note`` paragraph (what the page tests, say)."""
    unknown = sorted(set(tables) - set(TABLES))
    if unknown:
        raise ValueError(f"tables {', '.join(unknown)} unknown: choose from {', '.join(TABLES)}")
    groups = _group(runs)
    lines = [
        f"# {title}",
        "",
        f"{len(runs)} run{'' if len(runs) == 1 else 's'}. Final return: deterministic episodes of each run's best "
        f"design under the policy its `final_policy` names ({final_policy_counts(runs)}); mean ± standard error over "
        "seeds (n = seeds)." + paper_sources(tables),
        "",
        *([note, ""] if note else []),
    ]
    if "table2" in tables:
        lines += final_return_table(groups) + welch_table(groups) + order_table(groups) + aggregate_table(groups)
    if "table3" in tables:
        lines += pole_length_table(groups)
    if "table4" in tables:
        lines += wall_time_table(groups)
    if "designs" in tables:
        lines += designs_table(groups)
    return "\n".join(lines)


def _envs(groups) -> list[str]:
    return sorted({k[0] for k in groups}, key=_env_order)


def _schedulers(groups) -> list[str]:
    present = {k[1] for k in groups}
    return [s for s in SCHEDULERS if s in present] + sorted(present - set(SCHEDULERS))


def _main_budget(groups, env: str, scheduler: str) -> int | None:
    """``scheduler``'s largest budget on ``env`` (the env's main table), None without runs."""
    return max((b for (e, s, b) in groups if e == env and s == scheduler), default=None)


def _main_finals(groups, env: str, scheduler: str) -> list[float]:
    """Final returns of ``scheduler`` on ``env`` at its largest budget (the env's main table)."""
    budget = _main_budget(groups, env, scheduler)
    return [] if budget is None else _finals(groups[(env, scheduler, budget)])


def final_return_table(groups) -> list[str]:
    """Table 2: final return per scheduler and env, the paper's beside."""
    envs = _envs(groups)
    lines = ["## Final return (Table 2)", "", "| scheduler | " + " | ".join(envs) + " |", "|---|" + "---|" * len(envs)]
    for scheduler in _schedulers(groups):
        cells = []
        for env in envs:
            budget = _main_budget(groups, env, scheduler)
            finals = [] if budget is None else _finals(groups[(env, scheduler, budget)])
            paper = PAPER_FINAL_RETURN.get(scheduler, {}).get(env)
            # a dash: no finished run of this scheduler on this env yet
            cell = f"{_fmt_values(finals)} (n={len(finals)}, {_budget(budget)})" if finals else "–"
            cells.append(cell + (f"; paper {_fmt(paper)}" if paper else ""))
        lines.append(f"| {LABELS.get(scheduler, scheduler)} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def welch_table(groups) -> list[str]:
    """The paper's claims as tests: ECoDe against each baseline, and HyperBand against RandomSearch."""
    schedulers = _schedulers(groups)
    pairs = [("ecode", other) for other in schedulers if other != "ecode"] if "ecode" in schedulers else []
    pairs += [("hyperband", "random_search")] if {"hyperband", "random_search"} <= set(schedulers) else []
    rows = []
    for env in _envs(groups):
        for method, other in pairs:
            ours, theirs = _main_finals(groups, env, method), _main_finals(groups, env, other)
            if not ours or not theirs:
                continue
            p = welch_p_value(ours, theirs)
            better = statistics.fmean(ours) > statistics.fmean(theirs)
            rows.append(
                f"| {env} | {LABELS.get(method, method)} | {LABELS.get(other, other)} | {_fmt_values(ours)} | "
                f"{_fmt_values(theirs)} | {'yes' if better else 'no'} | {'–' if p is None else f'{p:.3g}'} |"
            )
    if not rows:
        return []
    return [
        "## ECoDe against each baseline, HyperBand against RandomSearch (Welch's t-test, two-sided)",
        "",
        "| env | method | against | method's return | other's return | method better | p |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def order_table(groups) -> list[str]:
    """Each env's ranking of the methods by mean final return, the paper's (of the methods both have) beside."""
    rows = []
    for env in _envs(groups):
        ours = {s: statistics.fmean(f) for s in _schedulers(groups) if (f := _main_finals(groups, env, s))}
        paper = {s: PAPER_FINAL_RETURN[s][env][0] for s in ours if env in PAPER_FINAL_RETURN.get(s, {})}
        if len(ours) < 2:
            continue
        rank = lambda means: " > ".join(LABELS.get(s, s) for s in sorted(means, key=means.get, reverse=True))  # noqa: E731
        same = [s for s in ours if s in paper]
        agree = sorted(same, key=ours.get) == sorted(same, key=paper.get)
        verdict = ("yes" if agree else "no") if len(same) >= 2 else "–"  # under two shared methods, no order to test
        rows.append(f"| {env} | {rank(paper) or '–'} | {rank(ours)} | {verdict} |")
    if not rows:
        return []
    return [
        "## The paper's order against ours (by mean final return)",
        "",
        "| env | paper | ours | same order (methods in both) |",
        "|---|---|---|---|",
        *rows,
        "",
    ]


def paper_normalized(env: str, value: float) -> float | None:
    """``value`` on the paper's scale for ``env``: 0 is the paper's RandomSearch, 1 its ECoDe (None without both)."""
    low, high = PAPER_FINAL_RETURN["random_search"].get(env), PAPER_FINAL_RETURN["ecode"].get(env)
    if low is None or high is None or high[0] == low[0]:
        return None
    return (value - low[0]) / (high[0] - low[0])


def iqm_with_ci(scores: dict[str, list[float]], samples: int = BOOTSTRAP_SAMPLES, seed: int = 0):
    """Interquartile mean of all ``scores`` (env -> runs' scores) and its 95% stratified bootstrap interval
    (runs resampled within each env), as rliable reports aggregates.

    Written here because scipy's ``bootstrap`` resamples one pooled sample, not within each env.

    Examples:
        >>> iqm, low, high = iqm_with_ci({"a": [0.0, 1.0, 2.0, 3.0], "b": [1.0, 1.0]}, samples=200)
        >>> round(iqm, 3), low <= iqm <= high
        (1.25, True)
    """
    import numpy as np
    from scipy import stats

    rng = np.random.default_rng(seed)
    arrays = [np.asarray(v, dtype=float) for v in scores.values() if v]
    pooled = np.concatenate(arrays)
    boot = [
        stats.trim_mean(np.concatenate([a[rng.integers(0, len(a), len(a))] for a in arrays]), 0.25)
        for _ in range(samples)
    ]
    return float(stats.trim_mean(pooled, 0.25)), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def aggregate_table(groups) -> list[str]:
    """Each method's IQM of paper-normalised final returns over the envs it ran, with a bootstrap interval."""
    rows = []
    for scheduler in _schedulers(groups):
        scores = {}
        for env in _envs(groups):
            normalized = [paper_normalized(env, v) for v in _main_finals(groups, env, scheduler)]
            if normalized and None not in normalized:
                scores[env] = normalized
        if scores:
            iqm, low, high = iqm_with_ci(scores)
            runs = sum(len(v) for v in scores.values())
            label = LABELS.get(scheduler, scheduler)
            rows.append(f"| {label} | {', '.join(scores)} | {runs} | {iqm:.2f} [{low:.2f}, {high:.2f}] |")
    if not rows:
        return []
    return [
        "## Aggregate over envs (interquartile mean, 95% stratified bootstrap interval)",
        "",
        "Final returns normalised per env on the paper's scale: 0 is the paper's RandomSearch, 1 its ECoDe.",
        "",
        "| method | envs | runs | IQM [95% interval] |",
        "|---|---|---|---|",
        *rows,
        "",
    ]


def pole_length_table(groups) -> list[str]:
    """Table 3: CartPole's best pole length per budget."""
    cartpole = {k: v for k, v in groups.items() if k[0] == "cartpole"}
    if not cartpole:
        return []
    budgets = sorted({k[2] for k in cartpole} | set(PAPER_POLE_LENGTH["ecode"]))
    lines = [
        "## CartPole pole length per budget (Table 3; configured optimum 1.425)",
        "",
        "| scheduler | " + " | ".join(_budget(b) for b in budgets) + " |",
        "|---|" + "---|" * len(budgets),
    ]
    for scheduler in _schedulers(cartpole):
        cells = []
        for budget in budgets:
            lengths = [
                r.summary["best_design"]["pole_length"] for r in cartpole.get(("cartpole", scheduler, budget), [])
            ]
            paper = PAPER_POLE_LENGTH.get(scheduler, {}).get(budget)
            cell = f"{_fmt_values(lengths, 3)} (n={len(lengths)})" if lengths else "–"
            cells.append(cell + (f"; paper {_fmt(paper, 2)}" if paper else ""))
        lines.append(f"| {LABELS.get(scheduler, scheduler)} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def wall_time_table(groups) -> list[str]:
    """Table 4: minutes of search per run, beside the paper's 64-core ECoDe run times."""
    lines = [
        "## Wall time per run (Table 4)",
        "",
        "Search time per run as the run measured it (`search_wall_time_s`). A run that shared its machine with other "
        "work took longer than it would alone: read such times as upper bounds.",
        "",
        "| env | scheduler | budget | runs | minutes per run (mean ± SE) | paper ECoDe (64 cores) |",
        "|---|---|---|---|---|---|",
    ]
    for (env, scheduler, budget), group in groups.items():
        minutes = [r.summary.get("search_wall_time_s", r.summary["wall_time_s"]) / 60 for r in group]
        paper = PAPER_HOURS.get(env) if scheduler == "ecode" else None
        lines.append(
            f"| {env} | {LABELS.get(scheduler, scheduler)} | {budget:,} | {len(group)} | "
            f"{_fmt_values(minutes)} | {'' if paper is None else f'{paper * 60:.0f} min'} |"
        )
    return [*lines, ""]


def _default_design(env: str) -> dict[str, float]:
    """The env's default design by parameter name; empty for an env the registry does not know."""
    from ecode.envs import get_design_space

    try:
        space = get_design_space(env)
    except ValueError:  # the registry's "unknown env" error
        return {}
    return dict(zip(space.names, space.default, strict=True))


def _design_cell(values: list[float], default: float | None) -> str:
    """``median (ratio to the default×) [min, max]`` of one parameter over seeds."""
    median = statistics.median(values)
    ratio = f" ({median / default:.2f}×)" if default else ""
    return f"{median:.3g}{ratio} [{min(values):.3g}, {max(values):.3g}]"


def designs_table(groups) -> list[str]:
    """Each env's best designs, parameter by parameter: median and range over seeds per scheduler (at its main
    budget), and the median's ratio to the default design."""
    lines = ["## Found designs", ""]
    lines.append(
        "Each scheduler's best design per run: the median over seeds, its ratio to the env's default, and the "
        "range [min, max]."
    )
    for env in _envs(groups):
        runs_of = {
            scheduler: [r for r in groups[(env, scheduler, budget)] if r.summary.get("best_design")]
            for scheduler in _schedulers(groups)
            if (budget := _main_budget(groups, env, scheduler)) is not None
        }
        runs_of = {s: runs for s, runs in runs_of.items() if runs}
        if not runs_of:
            continue
        default = _default_design(env)
        names = list(default) or list(next(iter(runs_of.values()))[0].summary["best_design"])
        header = " | ".join(f"{LABELS.get(s, s)} (n={len(runs)})" for s, runs in runs_of.items())
        lines += ["", f"### {env}", "", f"| parameter | default | {header} |", "|---|---|" + "---|" * len(runs_of)]
        for name in names:
            cells = [
                _design_cell([r.summary["best_design"][name] for r in runs], default.get(name))
                for runs in runs_of.values()
            ]
            shown = f"{default[name]:.3g}" if name in default else "–"
            lines.append(f"| {name} | {shown} | " + " | ".join(cells) + " |")
    return [*lines, ""]


HEADLINE_ENVS = {
    "cartpole": "CartPole",
    "acrobot": "Acrobot",
    "hopper": "Hopper",
    "walker2d": "Walker2d",
    "ant": "Ant",
    "humanoid": "Humanoid",
}


def headline_table(runs: list[Run]) -> list[str]:
    """The README's table: ECoDe's final return per env beside the paper's, and HyperBand's and RandomSearch's."""
    groups = _group(runs)

    def cell(env: str, scheduler: str) -> str:
        finals = _main_finals(groups, env, scheduler)
        return f"{_fmt_values(finals)} ({len(finals)})" if finals else "not run yet"

    lines = [
        "| env | ECoDe (ecode) | ECoDe (paper) | HyperBand (ecode) | RandomSearch (ecode) |",
        "|---|---|---|---|---|",
    ]
    for env, name in HEADLINE_ENVS.items():
        paper = PAPER_FINAL_RETURN["ecode"][env][0]
        lines.append(
            f"| {name} | {cell(env, 'ecode')} | {paper:.1f} | {cell(env, 'hyperband')} | {cell(env, 'random_search')} |"
        )
    return lines


def collect(dirs: Iterable[str | Path], into: str | Path) -> int:
    """Adds the finished runs under ``dirs`` to the collected runs in ``into`` (see :mod:`ecode.rundata`);
    returns how many runs ``into`` then holds."""
    # a sweep with no finished run yet adds nothing: the folder's collected runs are still reported
    runs = [r for r in _runs_under(dirs) if not holds_data(r.path) or Path(r.path) != Path(into)]
    old = load_data(into) if holds_data(into) else []
    records = merge_data(old, [(r.summary, r.trials) for r in runs])
    if records:
        write_data(into, records)
    return len(records)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m ecode.report", description=__doc__.split("\n\n")[0])
    parser.add_argument("dirs", nargs="*", help="run or sweep directories (searched for summary.json)")
    parser.add_argument("--out", help="write the markdown here (default: print it)")
    parser.add_argument("--plots", help="write PNG figures into this directory")
    parser.add_argument(
        "--collect", metavar="FOLDER", help="first add the runs to FOLDER's collected runs, then report from FOLDER"
    )
    parser.add_argument(
        "--also", nargs="+", default=[], help="more run dirs or collected runs to report (not collected)"
    )
    parser.add_argument("--title", default="ecode results", help="the report's title")
    parser.add_argument("--command", help="the command the report says produced it (default: this one)")
    parser.add_argument("--note", default="", help="a markdown paragraph under the title")
    parser.add_argument("--tables", nargs="+", default=list(TABLES), help=f"parts to write ({', '.join(TABLES)})")
    args = parser.parse_args(argv)
    try:
        if not args.dirs and not args.collect:
            raise ValueError("give run or sweep directories, or --collect FOLDER of collected runs")
        if args.collect and args.dirs:
            collect(args.dirs, args.collect)
        own = find_runs([args.collect] if args.collect else args.dirs)
        runs = own + (find_runs(args.also) if args.also else [])
        text = report(runs, args.tables, args.title, args.note)
        if args.plots:
            from ecode.plots import plot_all

            figures = plot_all(own, args.plots)  # the --also runs have their figures on their own pages
            base = Path(args.out).resolve().parent if args.out else Path.cwd()
            text += (
                "\n## Figures\n\n"
                + "\n".join(f"![{p.stem}]({os.path.relpath(p.resolve(), base)})" for p in figures)
                + "\n"
            )
    except ValueError as error:
        print(f"ecode.report: error: {error}", file=sys.stderr)
        sys.exit(2)
    given = argv if argv is not None else sys.argv[1:]
    command = args.command or shlex.join(["python", "-m", "ecode.report", *given])
    write_markdown(text, command, args.out)


def write_markdown(text: str, command: str, out: str | None) -> None:
    """Writes a report to ``out`` (prints it if None), with ``Produced by `command`.`` after its title."""
    text = text.replace("\n\n", f"\n\nProduced by `{command}`.\n\n", 1)
    if out:
        Path(out).write_text(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
