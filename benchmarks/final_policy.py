"""Where a shared-UPN run's final policy comes from: the end of its best trial, or the end of the run.

Usage:
    python -m benchmarks.final_policy [--trials docs/results/table2/trials.jsonl.gz] [--envs hopper walker2d]
                                       [--runs RUN_DIR ...] [--episodes 50]
                                       [--out benchmarks/results/final_policy/ecode]

Under ``final_policy=best`` (the default) a shared-UPN run's final return is played by the UPN as it was when the
best trial ended, so the PPO iterations after that point train the UPN but never reach the final return. From a
table's collected trials this lists, run by run, the best trial's and the last trial's PPO-iteration spans and
training scores, and the share of the run's iterations that came after the best trial. With ``--runs`` (finished
shared-UPN run dirs made with ``final_policy=best``) it lists the same of each run and plays its best design
under both policies, ``best_policy.pt`` and ``policy.pt``, for ``--episodes`` deterministic episodes from the
same start states, with Welch's and the paired two-sided p-values over the runs.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from collections import defaultdict
from pathlib import Path

import torch

from benchmarks.eval_modes import evaluate_run
from ecode.report import mean_se, welch_p_value

#: schedulers whose trials all train one shared UPN
SHARED_SCHEDULERS = ("ecode",)
POLICIES = ("best", "last")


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


def played_rows(run_dirs: list[str], episodes: int, seed: int) -> list[dict]:
    """Each run's trials (``trial_row``) and its best design played under its best trial's policy and its
    final one."""
    rows = []
    for run in run_dirs:
        summary = json.loads((Path(run) / "summary.json").read_text())
        if summary["final_policy"] != "best":
            raise ValueError(f"{run} was made with final_policy={summary['final_policy']}: give runs of best")
        trials = [json.loads(line) for line in (Path(run) / "trials.jsonl").read_text().splitlines()]
        row = trial_row((summary["env"], summary["scheduler"], summary["seed"]), trials)
        row.update(run=str(run), final_return=summary["final_return_mean"], played={})
        for policy in POLICIES:
            row["played"][policy] = evaluate_run(run, episodes, seed, policy)["mode"]["return_mean"]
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
        "| run | seed | last trial is the best design's | final return (10 episodes) | best trial's policy | "
        "final policy |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['run']} | {row['seed']} | {'yes' if row['last_is_best_config'] else 'no'} | "
            f"{row['final_return']:.1f} | {row['played']['best']:.1f} | {row['played']['last']:.1f} |"
        )
    best, last = [r["played"]["best"] for r in rows], [r["played"]["last"] for r in rows]
    lines += [
        "",
        "| runs | best trial's policy | final policy | Welch p | paired p |",
        "|---|---|---|---|---|",
        "| {} | {:.1f} ± {:.1f} | {:.1f} ± {:.1f} | {} | {} |".format(
            len(rows), *mean_se(best), *mean_se(last), _p(welch_p_value(best, last)), _p(paired_p_value(best, last))
        ),
    ]
    return lines


def to_markdown(trials: list[dict], played: list[dict], episodes: int, command: str) -> str:
    lines = ["# Shared-UPN runs: the best trial's policy against the final one", "", f"Produced by `{command}`.", ""]
    if trials:
        lines += ["Trials of the collected runs (training scores):", "", *trials_markdown(trials), ""]
    if played:
        lines += [*played_markdown(played, episodes), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=Path, help="a table's trials.jsonl.gz")
    parser.add_argument("--envs", nargs="+", help="envs of --trials to list (default: all)")
    parser.add_argument("--runs", nargs="+", default=[], help="finished shared-UPN run dirs to play")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=12345, help="seed of the start states")
    parser.add_argument("--out", help="path stem for .md and .json (default: print only)")
    args = parser.parse_args(argv)
    if args.trials is None and not args.runs:
        parser.error("give --trials, --runs or both")
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    torch.set_num_threads(1)
    trials = trial_rows(load_trials(args.trials), args.envs) if args.trials else []
    played = played_rows(args.runs, args.episodes, args.seed)
    command = "python -m benchmarks.final_policy " + " ".join(sys.argv[1:] if argv is None else argv)
    text = to_markdown(trials, played, args.episodes, command)
    print(text)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.with_suffix(".md").write_text(text)
        data = {"command": command, "trials": trials, "played": played}
        out.with_suffix(".json").write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__":
    main()
