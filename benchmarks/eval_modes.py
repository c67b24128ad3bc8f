"""Evaluate finished runs' best policies with mode actions and with sampled actions.

Usage:
    python benchmarks/eval_modes.py RUN_DIR [RUN_DIR ...] [--labels A B ...] [--episodes 50]
                                    [--policy best|last] [--out benchmarks/results/hopper_eval_modes]

A run's ``final_return_mean`` comes from deterministic episodes (the mode of the policy's action distribution),
its ``best_score`` from the training episodes of the best trial, whose actions were sampled. For each run this
plays ``--episodes`` episodes of the best design under ``best_policy.pt`` both ways, from the same start states,
and writes the returns and episode lengths beside the run's own two numbers (markdown and JSON). ``--labels``
names the group of each run dir (say the setting it was run with); a mean per group ends the table.
``--policy last`` plays the run's final policy (``policy.pt``: the shared UPN, or the best design's own policy)
instead of the one kept when the best trial ended.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from ecode.render import load_best_policy
from ecode.report import mean_se
from ecode.rundata import best_trial_record, read_trials
from ecode.upn.trainer import SHARED_KEY

MODES = {"mode": ExplorationType.DETERMINISTIC, "sampled": ExplorationType.RANDOM}


@torch.no_grad()
def play(env, actor, episodes: int, mode: ExplorationType, seed: int) -> tuple[list[float], list[int], float]:
    """Returns and lengths of one episode in each of the env's ``episodes`` sub-envs, and the mean scale of the
    policy's action distribution (before its tanh) over the steps played."""
    env.set_seed(seed)
    torch.manual_seed(seed)
    td = env.reset()
    total = torch.zeros(episodes)
    length = torch.zeros(episodes, dtype=torch.long)
    running = torch.ones(episodes, dtype=torch.bool)
    scale, steps = 0.0, 0
    with set_exploration_type(mode):
        for _ in range(int(env.base_env.max_episode_steps)):
            td = env.step(actor(td))
            if "scale" in td.keys():  # continuous actions
                scale += float(td["scale"].mean(-1).reshape(episodes)[running].sum())
                steps += int(running.sum())
            reward = td["next", "reward"].reshape(episodes)
            total += torch.where(running, reward, torch.zeros_like(reward))
            length += running.long()
            running &= ~td["next", "done"].reshape(episodes)
            if not running.any():
                break
            td = td["next"]
    return total.tolist(), length.tolist(), scale / steps if steps else float("nan")


def last_weights(run_dir: str, summary: dict) -> dict:
    """The actor weights of the run's final policy of its best design (``policy.pt``)."""
    policies = torch.load(Path(run_dir) / "policy.pt", weights_only=False)["policies"]
    if summary["policy_mode"] == "shared":
        return policies[SHARED_KEY]["actor"]
    trials = read_trials(run_dir)
    return policies[best_trial_record(summary, trials)["config_id"]]["actor"]


def evaluate_run(run_dir: str, episodes: int, seed: int, policy: str = "best") -> dict:
    summary, _, env, actor = load_best_policy(run_dir, num_envs=episodes, seed=seed)
    if policy == "last":
        actor.load_state_dict(last_weights(run_dir, summary))
    row = {
        "run": str(run_dir),
        "seed": summary["seed"],
        "best_score": summary["best_score"],
        "final_return_mean": summary["final_return_mean"],
        "policy": policy,
    }
    for name, mode in MODES.items():
        returns, lengths, scale = play(env, actor, episodes, mode, seed)
        row[name] = {
            "return_mean": statistics.fmean(returns),
            "return_std": statistics.pstdev(returns),
            "length_mean": statistics.fmean(lengths),
            "action_scale": scale,
        }
    env.close()
    return row


def to_markdown(rows: list[dict], labels: list[str], episodes: int, command: str) -> str:
    lines = [
        f"# {'Best' if rows[0]['policy'] == 'best' else 'Final'} policies: mode actions against sampled actions",
        "",
        f"Produced by `{command}`.",
        "",
        f"{episodes} episodes each way, from the same start states; `best_score` is the run's training score "
        "(sampled actions), `final_return` its 10 deterministic episodes.",
        "",
        "| group | seed | best training score | final return | mode actions | sampled actions | "
        "mode length | sampled length | action scale (sampled) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, row in zip(labels, rows):
        lines.append(
            f"| {label} | {row['seed']} | {row['best_score']:.1f} | {row['final_return_mean']:.1f} | "
            f"{row['mode']['return_mean']:.1f} ± {row['mode']['return_std']:.1f} | "
            f"{row['sampled']['return_mean']:.1f} ± {row['sampled']['return_std']:.1f} | "
            f"{row['mode']['length_mean']:.0f} | {row['sampled']['length_mean']:.0f} | "
            f"{row['sampled']['action_scale']:.3f} |"
        )
    lines += [
        "",
        "| group | runs | best training score | mode actions | sampled actions | action scale (sampled) |",
        "|---|---|---|---|---|---|",
    ]
    for label in dict.fromkeys(labels):
        group = [row for lab, row in zip(labels, rows) if lab == label]
        cells = [
            mean_se([r["best_score"] for r in group]),
            mean_se([r["mode"]["return_mean"] for r in group]),
            mean_se([r["sampled"]["return_mean"] for r in group]),
        ]
        scales = [r["sampled"]["action_scale"] for r in group]
        text = ["{:.1f} ± {:.1f}".format(*c) for c in cells]
        text.append("{:.3f} ± {:.3f}".format(*mean_se(scales)) if all(s == s for s in scales) else "–")  # NaN: discrete
        lines.append(f"| {label} | {len(group)} | " + " | ".join(text) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--labels", nargs="+", help="one group label per run dir (default: all one group)")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=12345, help="seed of the start states")
    parser.add_argument("--policy", choices=("best", "last"), default="best", help="the kept policy or the final one")
    parser.add_argument("--out", help="path stem for .md and .json (default: print only)")
    args = parser.parse_args(argv)
    labels = args.labels or ["runs"] * len(args.runs)
    if len(labels) != len(args.runs):
        parser.error(f"--labels has {len(labels)} labels for {len(args.runs)} run dirs: give one per run dir")
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    torch.set_num_threads(1)
    rows = []
    for run in args.runs:
        rows.append(evaluate_run(run, args.episodes, args.seed, args.policy))
        print(json.dumps(rows[-1]), flush=True)
    command = "python benchmarks/eval_modes.py " + " ".join(sys.argv[1:] if argv is None else argv)
    text = to_markdown(rows, labels, args.episodes, command)
    print(text)
    if args.out:
        Path(args.out).with_suffix(".md").write_text(text)
        Path(args.out).with_suffix(".json").write_text(
            json.dumps({"command": command, "rows": [dict(r, group=g) for g, r in zip(labels, rows)]}, indent=2) + "\n"
        )


if __name__ == "__main__":
    main()
