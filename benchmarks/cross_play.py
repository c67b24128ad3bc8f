"""Play each finished run's final policy on every run's best design: is a method ahead by its design or its policy?

Usage:
    python -m benchmarks.cross_play RUN_DIR [RUN_DIR ...] [--episodes 10] [--seed 0]
                                    [--out benchmarks/results/cross_play/ant]

The runs must be of one env. Each run contributes its best design and the policy it kept for it
(``best_policy.pt``, the one that played its final return). Every policy plays every design for ``--episodes``
deterministic episodes from the same start states, so the diagonal replays each run's final return and the
other cells show the policy on a design it was not chosen for. A shared UPN takes the design as input, so it
can play any design of the space. The table groups the cells by the methods of the policy and of the design:
a method whose designs play higher under every method's policy is ahead by its design; one whose policy plays
higher on every method's designs is ahead by its policy.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import defaultdict

import torch

from benchmarks import write_result
from benchmarks.eval_modes import MODES, play
from ecode.render import load_best_policy
from ecode.report import mean_se


def load_runs(run_dirs: list[str], episodes: int, seed: int) -> list[dict]:
    """Each run's label, summary, env of its best design and actor; a one-line error for a dir that is not a
    finished run, or for runs of several envs."""
    runs = []
    for run_dir in run_dirs:
        try:
            summary, _, env, actor = load_best_policy(run_dir, num_envs=episodes, seed=seed)
        except ValueError as err:  # not a finished run of this ecode version
            raise SystemExit(f"cross_play: {err}") from err
        label = f"{summary['scheduler']} seed {summary['seed']}"
        runs.append({"run": run_dir, "label": label, "summary": summary, "env": env, "actor": actor})
    envs = sorted({r["summary"]["env"] for r in runs})
    if len(envs) > 1:
        raise SystemExit(f"cross_play: the runs are of several envs {envs}; give runs of one env")
    return runs


def cross_rows(runs: list[dict], episodes: int, seed: int) -> list[dict]:
    """One row per (policy's run, design's run): the mean return of the policy's episodes on the design."""
    rows = []
    for policy_run in runs:
        for design_run in runs:
            returns, _, _ = play(design_run["env"], policy_run["actor"], episodes, MODES["mode"], seed)
            row = {
                "policy": policy_run["label"],
                "policy_method": policy_run["summary"]["scheduler"],
                "design": design_run["label"],
                "design_method": design_run["summary"]["scheduler"],
                "return_mean": statistics.fmean(returns),
            }
            if policy_run is design_run:
                row["final_return_mean"] = policy_run["summary"]["final_return_mean"]
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def matrix_markdown(rows: list[dict]) -> list[str]:
    labels = list(dict.fromkeys(r["policy"] for r in rows))
    cell = {(r["policy"], r["design"]): r["return_mean"] for r in rows}
    lines = ["| policy ↓ / design → | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for policy in labels:
        values = [f"**{cell[policy, d]:.1f}**" if d == policy else f"{cell[policy, d]:.1f}" for d in labels]
        lines.append(f"| {policy} | " + " | ".join(values) + " |")
    return lines


def grouped_markdown(rows: list[dict]) -> list[str]:
    """Mean ± s.e. of the cells of each (policy method, design method), own-design cells apart."""
    groups: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in rows:
        own = r["policy"] == r["design"]
        groups[r["policy_method"], "own design" if own else r["design_method"]].append(r["return_mean"])
    lines = ["| policy's method | designs | cells | return, mean ± s.e. |", "|---|---|---|---|"]
    for (policy_method, design_method), values in sorted(groups.items()):
        mean, se = mean_se(values)
        lines.append(f"| {policy_method} | {design_method} | {len(values)} | {mean:.1f} ± {se:.1f} |")
    return lines


def replay_markdown(rows: list[dict]) -> list[str]:
    diagonal = [r for r in rows if "final_return_mean" in r]
    worst = max(abs(r["return_mean"] - r["final_return_mean"]) for r in diagonal)
    return [f"Own policy on own design against the run's recorded final return: largest difference {worst:.1f}."]


def to_markdown(rows: list[dict], episodes: int, command: str) -> str:
    lines = [
        "# Cross-play: every run's final policy on every run's best design",
        "",
        f"Each cell: mean return of {episodes} deterministic episodes from the same start states. The diagonal "
        "(bold) is each run on its own design. Command:",
        "",
        f"`{command}`",
        "",
        *matrix_markdown(rows),
        "",
        *replay_markdown(rows),
        "",
        "By method of the policy and of the design (a run's own design counted apart):",
        "",
        *grouped_markdown(rows),
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="finished run dirs of one env")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="path stem of the .json and .md results")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    torch.set_num_threads(1)
    runs = load_runs(args.runs, args.episodes, args.seed)
    rows = cross_rows(runs, args.episodes, args.seed)
    for r in runs:
        r["env"].close()
    command = "python -m benchmarks.cross_play " + " ".join(argv if argv is not None else sys.argv[1:])
    page = to_markdown(rows, args.episodes, command)
    print(page)
    write_result(args.out, page, {"command": command, "rows": rows})


if __name__ == "__main__":
    main()
