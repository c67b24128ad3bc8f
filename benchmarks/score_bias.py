"""How well does a trial's training score estimate its policy's return? Replays trials with a fixed policy.

Usage:
    python benchmarks/score_bias.py RUN_DIR [RUN_DIR ...] [--shape 5x1000 --shape 64x2112] [--repeats 12]
                                    [--out benchmarks/results/score_bias]

A trial of ECoDe's UPN trainer resets all its sub-envs together and steps them for a fixed number of steps;
``ppo.score=train`` scores it by the mean return of the last ``score_episodes`` (10) episodes that finished. Episodes
that reach the time limit end together, so that window can be filled by a burst of time-limit endings. For each
run dir this plays the run's best policy (``best_policy.pt``, sampled actions, as in training) on its best design
in trials of each ``--shape`` (sub-envs x steps per sub-env; ECoDe's Hopper trials are 5, 15 or 45 sub-envs x 1001
steps and 64 x 2112), ``--repeats`` times each, and compares estimators of the policy's return with the mean return
of every sub-env's first episode (each starts at a reset, so for a fixed policy an unbiased sample):

* ``last 10``: the mean of the last 10 episodes to finish (``ppo.score=train``);
* ``second half``: the mean of all episodes that finished in the trial's second half of steps;
* ``all``: the mean of all episodes that finished;
* ``started``: the mean of the last 10 episodes to *start* (and of those tied with the 10th) among those that
  started at least an episode limit before the trial's end (``ppo.score=train_started``): each of them finished
  whatever its length, and which are chosen depends only on when they started, i.e. on the episodes before them,
  not on their own outcome.

The policy does not learn during the replay, so this measures the estimators' bias alone, not the lag of a score
behind a learning policy.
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
from ecode.upn.scoring import episodes_with_room  # ppo.score=train_started's choice of episodes

ESTIMATORS = ("last 10", "second half", "all", "started")


def episodes(reward: torch.Tensor, done: torch.Tensor) -> list[tuple[int, int, int, float]]:
    """(end step, start step, sub-env, return) of every episode that finished in a ``[sub-env, step]`` rollout."""
    ends = []
    for env in range(reward.shape[0]):
        total, start = 0.0, 0
        for t, (r, d) in enumerate(zip(reward[env].tolist(), done[env].tolist())):
            total += r
            if d:
                ends.append((t, start, env, total))
                total, start = 0.0, t + 1
    return sorted(ends)


def estimates(ends: list[tuple[int, int, int, float]], steps: int, limit: int) -> dict[str, float | None]:
    """Each estimator's value for one trial's finished episodes (None where no episode qualifies)."""

    def mean(values):
        return statistics.fmean(values) if values else None

    first = {}
    for _, _, env, ret in ends:
        first.setdefault(env, ret)
    return {
        "last 10": mean([r for *_, r in ends[-10:]]),
        "second half": mean([r for t, *_, r in ends if t >= steps // 2]),
        "all": mean([r for *_, r in ends]),
        "started": mean(episodes_with_room([(start, r) for _, start, _, r in ends], steps - limit, 10)),
        "first episodes": mean(list(first.values())),
    }


@torch.no_grad()
def replay(run_dir: str, num_envs: int, steps: int, repeats: int, seed: int) -> list[dict[str, float | None]]:
    """``repeats`` trials of ``num_envs`` sub-envs x ``steps``, stepped together as one batch of sub-envs."""
    _, _, env, actor = load_best_policy(run_dir, num_envs=num_envs * repeats, seed=seed)
    limit = int(env.base_env.max_episode_steps)
    torch.manual_seed(seed)
    with set_exploration_type(ExplorationType.RANDOM):
        data = env.rollout(steps, actor, break_when_any_done=False)
    env.close()
    reward = data["next", "reward"].reshape(repeats, num_envs, steps)
    done = data["next", "done"].reshape(repeats, num_envs, steps)
    return [estimates(episodes(reward[k], done[k]), steps, limit) for k in range(repeats)]


def parse_shape(text: str) -> tuple[int, int]:
    try:
        envs, steps = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shape {text!r} is invalid: write SUBENVSxSTEPS, say 64x2112") from None
    if envs < 1 or steps < 1:
        raise argparse.ArgumentTypeError(f"--shape {text!r} is invalid: both numbers must be at least 1")
    return envs, steps


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--shape", type=parse_shape, action="append", help="SUBENVSxSTEPS (repeatable)")
    parser.add_argument("--repeats", type=int, default=12)
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--out", help="path stem for .md and .json (default: print only)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    shapes = args.shape or [(5, 1001), (64, 2112)]
    torch.set_num_threads(1)
    command = "python benchmarks/score_bias.py " + " ".join(sys.argv[1:] if argv is None else argv)
    lines = [
        "# Training-score estimators against the policy's return (fixed policy, sampled actions)",
        "",
        f"Produced by `{command}`.",
        "",
        "Mean ± SE over the repeats; `first episodes` (each sub-env's first episode, from a reset) is the "
        "unbiased reference. Bias = estimator − reference.",
        "",
        "| run | trial shape | first episodes | " + " | ".join(ESTIMATORS) + " |",
        "|---|---|---|" + "---|" * len(ESTIMATORS),
    ]
    rows = []
    for run in args.runs:
        for num_envs, steps in shapes:
            trials = replay(run, num_envs, steps, args.repeats, args.seed)
            cells = {}
            for name in ("first episodes", *ESTIMATORS):
                values = [t[name] for t in trials if t[name] is not None]
                cells[name] = mean_se(values) if values else None
            row = {
                "run": run,
                "num_envs": num_envs,
                "steps": steps,
                "trials": trials,
                "mean_se": {k: list(v) if v else None for k, v in cells.items()},
            }
            rows.append(row)
            print(json.dumps(row["mean_se"]), flush=True)
            ref = cells["first episodes"][0] if cells["first episodes"] else None

            def fmt(name):
                cell = cells[name]
                if cell is None:
                    return "–"
                text = f"{cell[0]:.1f} ± {cell[1]:.1f}"
                return text if ref is None or name == "first episodes" else f"{text} ({cell[0] - ref:+.0f})"

            lines.append(
                f"| {Path(run).name} ({Path(run).parent.name}) | {num_envs}x{steps} | "
                + " | ".join(fmt(n) for n in ("first episodes", *ESTIMATORS))
                + " |"
            )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        Path(args.out).with_suffix(".md").write_text(text)
        Path(args.out).with_suffix(".json").write_text(json.dumps({"command": command, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
