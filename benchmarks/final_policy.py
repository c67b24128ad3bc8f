"""Which policy should play a run's best design at the end: its best trial's, its latest, or the final one.

Usage:
    python -m benchmarks.final_policy [--trials docs/results/table2/trials.jsonl.gz] [--envs hopper walker2d]
                                       [--runs RUN_DIR ...] [--episodes 50]
                                       [--out benchmarks/results/final_policy/ecode]
    python -m benchmarks.final_policy --pool RESULT.json|runs.jsonl ... [--out benchmarks/results/final_policy/pooled]
    python -m benchmarks.final_policy --retrained docs/results/table2 ... [--envs hopper walker2d]
                                       [--out benchmarks/results/final_policy/retrained]
    python -m benchmarks.final_policy --switch docs/results/table2 ... --to latest [--envs hopper walker2d]
                                       [--out benchmarks/results/final_policy/switched]

A run keeps three policies for its best design: the policy as it was when the best trial ended (``best``), as
it was when the best design's last trial ended (``latest``) and at the end of the search (``last``). Under
``final_policy=best`` a shared-UPN run's final return is played by the first, so the PPO iterations after the
best trial train the UPN but never reach the final return. From a table's collected trials this lists, run by
run, the best trial's and the last trial's PPO-iteration spans and training scores, and the share of the run's
iterations that came after the best trial. With ``--runs`` (finished run dirs) it lists the same of each run and
plays its best design under each policy the run kept, for ``--episodes`` deterministic episodes from the same
start states, with the paired two-sided p-value of ``latest`` against ``best`` over the runs that have both.
``best`` and ``latest`` come from the run's checkpoint; a checkpoint from before ecode kept ``latest`` has it
only as ``best_policy.pt`` of a run evaluated under ``final_policy=latest``. ``--pool`` reads earlier results'
``.json`` files and tables' ``runs.jsonl`` (where each run records its final returns under both policies) and
compares ``latest`` with ``best`` over all their runs where the two differ, in all and env by env.
``--retrained`` reads tables' collected runs and counts, per env and scheduler, the runs whose best design
trained again after its best trial: only their final return depends on ``final_policy``, and of those only the
runs that recorded both returns can switch without training again.
``--switch`` rewrites those tables' collected runs (of ``--envs``) as if played under ``--to``: a run takes its
recorded returns under that policy, or keeps its returns where the two policies are one (its best design never
trained after its best trial); the others stay as they are, under their own ``final_policy``, for
``python -m benchmarks.paper`` to rerun, since it reruns a run whose ``final_policy`` is not its env's.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import statistics
import sys
from collections import defaultdict
from pathlib import Path

import torch

from benchmarks import write_result
from benchmarks.eval_modes import MODES, last_weights, play
from ecode.checkpoint import load_checkpoint
from ecode.render import load_best_policy
from ecode.report import mean_se
from ecode.rundata import holds_data, load_data, read_trials, trained_after_best, write_data

#: schedulers whose trials all train one shared UPN
SHARED_SCHEDULERS = ("ecode",)
POLICIES = ("best", "latest", "last")
#: the two policies a run records its final returns under (ecode.runner.COMPARED_POLICIES)
COMPARED = ("best", "latest")


def load_trials(path: Path) -> dict[tuple, list[dict]]:
    """A table's collected trials (``trials.jsonl.gz``), grouped by run key, in the order they ran."""
    runs: dict[tuple, list[dict]] = defaultdict(list)
    with gzip.open(path, "rt") as lines:
        for line in lines:
            row = json.loads(line)
            runs[tuple(row["run"])].append(row)
    return {key: sorted(trials, key=lambda t: t["trial_id"]) for key, trials in runs.items()}


def trial_row(key: tuple, trials: list[dict]) -> dict:
    """The best and the last trial of one run, and the share of its PPO iterations after the best trial."""
    scored = [t for t in trials if not t["failed"]]
    best = max(scored, key=lambda t: t["score"])
    last = trials[-1]
    total = max(t["ppo_iterations"][1] for t in trials)
    return {
        "env": key[0],
        "scheduler": key[1],
        "seed": key[2],
        "best": {k: best[k] for k in ("trial_id", "bracket", "rung", "score", "ppo_iterations")},
        "last": {k: last[k] for k in ("trial_id", "bracket", "rung", "score", "ppo_iterations")},
        "iterations": total,
        "after_best": (total - best["ppo_iterations"][1]) / total,
        "last_is_best_config": last["config_id"] == best["config_id"],
    }


def trial_rows(trials: dict[tuple, list[dict]], envs: list[str] | None) -> list[dict]:
    """``trial_row`` of every shared-UPN run of ``envs`` (all, if None), by env and seed."""
    keys = [k for k in trials if k[1] in SHARED_SCHEDULERS and (envs is None or k[0] in envs)]
    return [trial_row(k, trials[k]) for k in sorted(keys, key=lambda k: (k[0], k[2]))]


def kept_policies(run_dir: Path, summary: dict) -> dict[str, dict]:
    """The actor weights of each policy the run kept for its best design (see the module docstring)."""
    saved = load_checkpoint(run_dir / "checkpoint.pt")
    policies = {"best": saved["best_weights"]["actor"]}
    if saved.get("latest_weights") is not None:
        policies["latest"] = saved["latest_weights"]["actor"]
    elif summary["final_policy"] == "latest":
        policies["latest"] = torch.load(run_dir / "best_policy.pt", weights_only=True)["actor"]
    policies["last"] = last_weights(str(run_dir), summary)
    return policies


def played_rows(run_dirs: list[str], episodes: int, seed: int) -> list[dict]:
    """Each run's trials (``trial_row``) and its best design played under each policy it kept."""
    rows = []
    for run in map(Path, run_dirs):
        summary = json.loads((run / "summary.json").read_text())
        trials = read_trials(run)
        row = trial_row((summary["env"], summary["scheduler"], summary["seed"]), trials)
        row.update(run=str(run), final_policy=summary["final_policy"], final_return=summary["final_return_mean"])
        _, _, env, actor = load_best_policy(run, num_envs=episodes, seed=seed)
        row["played"] = {}
        for name, weights in kept_policies(run, summary).items():
            actor.load_state_dict(weights)
            returns, _, _ = play(env, actor, episodes, MODES["mode"], seed)
            row["played"][name] = statistics.fmean(returns)
        env.close()
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def paired_p_value(a: list[float], b: list[float]) -> float | None:
    """Two-sided p-value of the paired t-test; None with fewer than 2 pairs or no spread in the differences."""
    differences = [x - y for x, y in zip(a, b)]
    if len(differences) < 2 or len(set(differences)) == 1:
        return None
    from scipy import stats

    return float(stats.ttest_rel(a, b).pvalue)


def _p(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def trials_markdown(rows: list[dict]) -> list[str]:
    lines = [
        "| env | seed | best trial (bracket, rung) | its iterations | its score | last trial (bracket, rung) | "
        "its iterations | its score | iterations after the best trial |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        best, last = row["best"], row["last"]
        lines.append(
            f"| {row['env']} | {row['seed']} | {best['trial_id']} ({best['bracket']}, {best['rung']}) | "
            f"{best['ppo_iterations'][0]}-{best['ppo_iterations'][1]} | {best['score']:.1f} | "
            f"{last['trial_id']} ({last['bracket']}, {last['rung']}) | "
            f"{last['ppo_iterations'][0]}-{last['ppo_iterations'][1]} | {last['score']:.1f} | "
            f"{row['after_best']:.0%} |"
        )
    return lines


def played_markdown(rows: list[dict], episodes: int) -> list[str]:
    lines = [
        f"The runs' trials, and their best designs played for {episodes} deterministic episodes under each policy "
        "from the same start states:",
        "",
        *trials_markdown(rows),
        "",
        "| run | seed | last trial is the best design's | final return (10 episodes, its `final_policy`) | "
        + " | ".join(f"`{name}`" for name in POLICIES)
        + " |",
        "|---|---|---|---|" + "---|" * len(POLICIES),
    ]
    for row in rows:
        cells = [f"{row['played'][name]:.1f}" if name in row["played"] else "–" for name in POLICIES]
        lines.append(
            f"| {row['run']} | {row['seed']} | {'yes' if row['last_is_best_config'] else 'no'} | "
            f"{row['final_return']:.1f} (`{row['final_policy']}`) | " + " | ".join(cells) + " |"
        )
    both = [r["played"] for r in rows if {"best", "latest"} <= r["played"].keys()]
    best, latest = [p["best"] for p in both], [p["latest"] for p in both]
    if both:
        lines += [
            "",
            "| runs with both | `best` | `latest` | `latest` higher | paired p |",
            "|---|---|---|---|---|",
            "| {} | {:.1f} ± {:.1f} | {:.1f} ± {:.1f} | {} of {} | {} |".format(
                len(both),
                *mean_se(best),
                *mean_se(latest),
                sum(b < a for b, a in zip(best, latest)),
                len(both),
                _p(paired_p_value(latest, best)),
            ),
        ]
    return lines


def _scheduler_of(row: dict) -> str | None:
    """The scheduler of an earlier result's played run, from its run dir's name (``<env>_<scheduler>_seed<N>``)."""
    if "scheduler" in row:
        return row["scheduler"]
    name = Path(row.get("run", "")).name.split(",")[0]
    prefix, suffix = f"{row['env']}_", f"_seed{row['seed']}"
    return name[len(prefix) : -len(suffix)] if name.startswith(prefix) and name.endswith(suffix) else None


def recorded_rows(path: Path) -> list[dict]:
    """The runs of a table's ``runs.jsonl`` that recorded their final returns under both ``best`` and ``latest``
    (``final_returns_by_policy``, from the same start states)."""
    rows = []
    for line in path.read_text().splitlines():
        summary = json.loads(line)
        by_policy = summary.get("final_returns_by_policy") or {}
        if {"best", "latest"} <= by_policy.keys():
            rows.append(
                {
                    "env": summary["env"],
                    "scheduler": summary["scheduler"],
                    "seed": summary["seed"],
                    "best_score": summary.get("best_score"),
                    "best": statistics.fmean(by_policy["best"]),
                    "latest": statistics.fmean(by_policy["latest"]),
                }
            )
    return rows


def pooled_rows(paths: list[Path]) -> list[dict]:
    """The runs that kept both ``best`` and ``latest``: played ones of earlier results (``--out``'s ``.json``)
    and recorded ones of tables' ``runs.jsonl``. A run in both counts once, with its recorded returns; a rerun
    whose best trial scored otherwise (its search did not replay, e.g. on another machine) is another search,
    so both count."""
    recorded = [row for path in paths if path.suffix == ".jsonl" for row in recorded_rows(path)]
    scores = {(r["env"], r["scheduler"], r["seed"]): r["best_score"] for r in recorded}
    played = []
    for path in (p for p in paths if p.suffix != ".jsonl"):
        for row in json.loads(path.read_text())["played"]:
            key = (row["env"], _scheduler_of(row), row["seed"])
            if {"best", "latest"} <= row["played"].keys() and not _same_search(row, scores, key):
                played.append({"env": row["env"], "scheduler": key[1], "seed": row["seed"], **row["played"]})
    return played + recorded


def _same_search(row: dict, scores: dict, key: tuple) -> bool:
    """Whether a played run is also among the recorded ones: the same key and, where both know it, the same
    best-trial score."""
    if key not in scores:
        return False
    played_score, recorded_score = (row.get("best") or {}).get("score"), scores[key]
    return played_score is None or recorded_score is None or math.isclose(played_score, recorded_score)


def _pooled_line(label: str, differ: list[dict]) -> str:
    """One row of ``pooled_markdown``'s table: ``latest`` against ``best`` over the runs in ``differ``."""
    differences = [r["latest"] - r["best"] for r in differ]
    if not differ:
        return f"| {label} | 0 | – | – | – | – |"
    counts = f"| {label} | {len(differ)} | {sum(d > 0 for d in differences)} of {len(differ)} | "
    mean = f"{statistics.fmean(differences):.1f}"
    if len(differ) < 2:  # one pair has no spread, so neither test applies
        return f"{counts}{mean} | – | – |"
    from scipy import stats

    wilcoxon = float(stats.wilcoxon(differences).pvalue)
    paired = paired_p_value([r["latest"] for r in differ], [r["best"] for r in differ])
    return f"{counts}{mean} | {_p3(paired)} | {_p3(wilcoxon)} |"


def pooled_markdown(rows: list[dict]) -> list[str]:
    """``latest`` against ``best`` over the pooled runs where the two are different policies, in all and by env."""
    differ = [r for r in rows if r["latest"] != r["best"]]
    envs = sorted({r["env"] for r in rows})
    lines = [
        f"Pooled over {', '.join(envs)}: {len(rows)} runs kept both policies; on {len(rows) - len(differ)} they "
        "play the same returns (mostly the same policy: the best trial was the best design's last), so the "
        "comparison is over the others.",
        "",
        "| envs | runs where they differ | `latest` higher | mean `latest` - `best` | paired t-test p | Wilcoxon p |",
        "|---|---|---|---|---|---|",
        _pooled_line("all", differ),
    ]
    if len(envs) > 1:
        lines += [_pooled_line(env, [r for r in differ if r["env"] == env]) for env in envs]
    return lines


def _p3(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


def retrained_rows(folders: list[Path], envs: list[str] | None = None) -> list[dict]:
    """Per env (of ``envs``; all, if None) and scheduler of the tables collected in ``folders``: how many runs
    there are, and how many of those had their best design train again after its best trial, with and without
    both returns recorded."""
    counts: dict[tuple, dict[str, int]] = {}
    for folder in folders:
        for summary, trials in load_data(folder):
            if envs is not None and summary["env"] not in envs:
                continue
            row = counts.setdefault((summary["env"], summary["scheduler"]), {"runs": 0, "recorded": 0, "not": 0})
            row["runs"] += 1
            if not trained_after_best(summary, trials):
                continue
            row["recorded" if summary.get("final_returns_by_policy") else "not"] += 1
    return [{"env": env, "scheduler": scheduler, **row} for (env, scheduler), row in sorted(counts.items())]


def switched_summary(summary: dict, trials: list[dict], to: str) -> dict | None:
    """``summary`` as if its run had played ``to`` (best or latest) at the end, or None where only a rerun can
    tell: its best design trained again after its best trial and the run did not record ``to``'s returns.

    Examples:
        >>> trials = [{"trial_id": 0, "config_id": 0}, {"trial_id": 1, "config_id": 0}]
        >>> recorded = {"best_trial": 0, "final_policy": "best", "final_returns_by_policy": {"latest": [1.0, 3.0]}}
        >>> switched = switched_summary(recorded, trials, "latest")
        >>> switched["final_policy"], switched["final_return_mean"], switched["final_return_std"]
        ('latest', 2.0, 1.0)
        >>> switched_summary({"best_trial": 0, "final_policy": "best"}, trials, "latest") is None
        True
        >>> switched_summary({"best_trial": 1, "final_policy": "best", "final_returns": [5.0]}, trials, "latest")
        {'best_trial': 1, 'final_policy': 'latest', 'final_returns': [5.0]}
    """
    recorded = (summary.get("final_returns_by_policy") or {}).get(to)
    if recorded is not None:
        return summary | {
            "final_policy": to,
            "final_returns": recorded,
            "final_return_mean": statistics.fmean(recorded),
            "final_return_std": statistics.pstdev(recorded),
        }
    if summary.get("final_policy", "best") in COMPARED and not trained_after_best(summary, trials):
        return summary | {"final_policy": to}  # best and latest are the same weights, so the same returns
    return None


def switched_rows(folders: list[Path], to: str, envs: list[str] | None = None) -> list[dict]:
    """Rewrites the collected runs of ``folders`` (those of ``envs``; all, if None) that were played under
    another policy than ``to`` (see :func:`switched_summary`); returns a row per such run, saying how it
    switched (``recorded``, ``same policy``) or that it is left for a rerun."""
    rows = []
    for folder in folders:
        records = load_data(folder)
        for i, (summary, trials) in enumerate(records):
            if (envs is not None and summary["env"] not in envs) or summary.get("final_policy", "best") == to:
                continue
            switched = switched_summary(summary, trials, to)
            if switched is not None:
                records[i] = (switched, trials)
            recorded = to in (summary.get("final_returns_by_policy") or {})
            how = "left for a rerun" if switched is None else "recorded" if recorded else "same policy"
            after = None if switched is None else switched["final_return_mean"]
            rows.append(
                {
                    "table": folder.name,
                    "env": summary["env"],
                    "scheduler": summary["scheduler"],
                    "seed": summary["seed"],
                    "before": summary["final_return_mean"],
                    "after": after,
                    "how": how,
                }
            )
        write_data(folder, records)
    return rows


def _one_decimal(value: float | None) -> str:
    return "–" if value is None else f"{value:.1f}"


def switched_markdown(rows: list[dict], to: str) -> list[str]:
    """``switched_rows`` as a table, with what each run's final return became."""
    lines = [
        f"The collected runs that were played under another policy than `{to}`, and how each switched: "
        f"`recorded`, to the returns it recorded under `{to}`; `same policy`, as its best design never trained "
        "after its best trial; `left for a rerun`, as it did neither.",
        "",
        "| table | env | scheduler | seed | final return before | after | how |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['table']} | {r['env']} | {r['scheduler']} | {r['seed']} | {_one_decimal(r['before'])} | "
        f"{_one_decimal(r['after'])} | {r['how']} |"
        for r in rows
    ]
    left = sum(r["after"] is None for r in rows)
    return [*lines, "", f"In all, {len(rows) - left} of {len(rows)} runs switched; {left} left for a rerun."]


def retrained_markdown(rows: list[dict]) -> list[str]:
    """``retrained_rows`` as a table, with the total that a switch of ``final_policy`` would rerun."""
    lines = [
        "Runs whose best design trained again after its best trial: their final return depends on "
        "`final_policy`. Those that recorded their final returns under both policies switch without training "
        "again; the others rerun.",
        "",
        "| env | scheduler | runs | trained again, both recorded | trained again, rerun to switch |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {r['env']} | {r['scheduler']} | {r['runs']} | {r['recorded']} | {r['not']} |" for r in rows]
    total = sum(r["not"] for r in rows)
    return [*lines, "", f"In all, {total} of {sum(r['runs'] for r in rows)} runs rerun to switch."]


def to_markdown(trials: list[dict], played: list[dict], episodes: int, command: str) -> str:
    lines = [
        "# The best trial's policy, the best design's latest and the final one",
        "",
        f"Produced by `{command}`.",
        "",
    ]
    if trials:
        lines += ["Trials of the collected runs (training scores):", "", *trials_markdown(trials), ""]
    if played:
        lines += [*played_markdown(played, episodes), ""]
    return "\n".join(lines)


def _command(argv: list[str] | None) -> str:
    """The command line that produced a page, for its "Produced by" line."""
    return "python -m benchmarks.final_policy " + " ".join(sys.argv[1:] if argv is None else argv)


def _write_page(title: str, body: list[str], out: str | None, argv: list[str] | None) -> None:
    """Prints a page of ``--pool`` or ``--retrained`` and writes it to ``out``.md if given."""
    text = "\n".join([f"# {title}", "", f"Produced by `{_command(argv)}`.", "", *body, ""])
    print(text)
    if out:
        Path(out).with_suffix(".md").write_text(text)


def _require_tables(parser: argparse.ArgumentParser, flag: str, folders: list[Path]) -> None:
    """Exits with a one-line error naming ``flag`` and the first folder that holds no collected runs."""
    for folder in folders:
        if not holds_data(folder):
            parser.error(f"{flag} {folder}: no runs.jsonl there (give a table's folder, e.g. docs/results/table2)")


def retrained(
    parser: argparse.ArgumentParser,
    folders: list[Path],
    envs: list[str] | None,
    out: str | None,
    argv: list[str] | None,
) -> None:
    """``--retrained``: the count of runs a ``final_policy`` switch changes, written to ``out``.md if given."""
    _require_tables(parser, "--retrained", folders)
    try:
        rows = retrained_rows(folders, envs)
    except (json.JSONDecodeError, KeyError, TypeError, OSError) as error:
        parser.error(f"--retrained: not a table's collected runs ({type(error).__name__}: {error})")
    _write_page("The runs a switch of `final_policy` changes", retrained_markdown(rows), out, argv)


def switch(
    parser: argparse.ArgumentParser,
    folders: list[Path],
    to: str,
    envs: list[str] | None,
    out: str | None,
    argv: list[str] | None,
) -> None:
    """``--switch``: rewrites the tables' collected runs as played under ``to``; the page goes to ``out``.md."""
    _require_tables(parser, "--switch", folders)
    rows = switched_rows(folders, to, envs)
    _write_page(f"The collected runs switched to `final_policy={to}`", switched_markdown(rows, to), out, argv)


def pool(parser: argparse.ArgumentParser, paths: list[Path], out: str | None, argv: list[str] | None) -> None:
    """``--pool``: the paired comparison over earlier results' runs, written to ``out``.md if given."""
    for path in paths:
        if not path.is_file():
            parser.error(f"--pool {path}: no such file")
    try:
        rows = pooled_rows(paths)
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        parser.error(
            f"--pool: not a results .json of this benchmark nor a runs.jsonl ({type(error).__name__}: {error})"
        )
    _write_page("`latest` against `best`, pooled over envs", pooled_markdown(rows), out, argv)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=Path, help="a table's trials.jsonl.gz")
    parser.add_argument("--envs", nargs="+", help="envs of --trials, --retrained or --switch (default: all)")
    parser.add_argument("--runs", nargs="+", default=[], help="finished run dirs to play")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=12345, help="seed of the start states")
    parser.add_argument("--out", help="path stem for .md and .json (default: print only)")
    parser.add_argument(
        "--pool", nargs="+", type=Path, help="earlier results' .json files and tables' runs.jsonl to pool, alone"
    )
    parser.add_argument(
        "--retrained", nargs="+", type=Path, help="tables' folders whose runs a final_policy switch changes, alone"
    )
    parser.add_argument("--switch", nargs="+", type=Path, help="tables' folders to rewrite as played under --to")
    parser.add_argument("--to", choices=COMPARED, help="--switch: the final_policy the runs switch to")
    args = parser.parse_args(argv)
    if args.switch:
        if args.to is None:
            parser.error("--switch needs --to best or --to latest")
        switch(parser, args.switch, args.to, args.envs, args.out, argv)
        return
    if args.pool:
        pool(parser, args.pool, args.out, argv)
        return
    if args.retrained:
        retrained(parser, args.retrained, args.envs, args.out, argv)
        return
    if args.trials is None and not args.runs:
        parser.error("give --trials, --runs, both, or --pool")
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    torch.set_num_threads(1)
    trials = trial_rows(load_trials(args.trials), args.envs) if args.trials else []
    played = played_rows(args.runs, args.episodes, args.seed)
    command = _command(argv)
    text = to_markdown(trials, played, args.episodes, command)
    print(text)
    write_result(args.out, text, {"command": command, "trials": trials, "played": played})


if __name__ == "__main__":
    main()
