"""PPO update settings: throughput and learning, measured on one design.

Usage:
    python -m benchmarks.ppo_settings [--env hopper] [--steps 300000] [--seeds 0 1 2] [--backend batched]
                                      [--nthread 1] [--settings JSON ...] [--out benchmarks/results/ppo_settings]

Trains the env's default design with ``PPOTrainer`` for ``--steps`` env steps per seed (in trials of
45k steps, one policy, as ECoDe's mid-size trials) under several settings, each a JSON object of
``PPOConfig`` fields (default: the (num_envs, epochs, minibatch, frames per batch) grid below), starting
from the env's ``conf/ppo/<env>.yaml``, and reports env steps per second, the share of time in PPO
updates, the score of the last trial (mean return of its last 10 training episodes), mean and std over
seeds, and each trial's score (mean over seeds) as a learning curve. Writes ``<out>.json`` and ``<out>.md``.

Example (the Humanoid initial action noise, ``benchmarks/results/humanoid_init_scale.md``)::

    python -m benchmarks.ppo_settings --env humanoid --steps 1000000 --seeds 0 --nthread 2 \
        --settings '{"init_scale": 1.0, "overlap": true}' '{"init_scale": 0.3, "overlap": true}' \
        --out benchmarks/results/humanoid_init_scale
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import platform
import statistics
import time
from pathlib import Path

import torch

from benchmarks import write_result
from benchmarks.throughput import ppo_config
from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = {"minibatch_size": "minibatch", "frames_per_batch": "frames per batch"}
SETTINGS = [
    {"num_envs": 16, "epochs": 10, "minibatch_size": 256, "frames_per_batch": 2048},  # the first conf/ppo/mujoco.yaml
    {"num_envs": 64, "epochs": 10, "minibatch_size": 256, "frames_per_batch": 2048},
    {"num_envs": 64, "epochs": 10, "minibatch_size": 512, "frames_per_batch": 4096},
    {"num_envs": 64, "epochs": 10, "minibatch_size": 1024, "frames_per_batch": 4096},
    {"num_envs": 64, "epochs": 5, "minibatch_size": 512, "frames_per_batch": 4096},
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="hopper")
    parser.add_argument("--steps", type=int, default=300_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--backend", default="batched")
    parser.add_argument("--nthread", type=int, default=1, help="physics threads of the batched backend")
    parser.add_argument(
        "--settings",
        nargs="+",
        type=json.loads,
        default=SETTINGS,
        help="PPOConfig fields to set, one JSON object per setting",
    )
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "ppo_settings"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = ppo_config(args.env)
    design = get_design_space(args.env).default
    rows = []
    env_kwargs = {"backend": args.backend}
    if args.backend == "batched":
        env_kwargs["nthread"] = args.nthread
    keys = list(dict.fromkeys(k for setting in args.settings for k in setting))  # the table's setting columns
    for setting in args.settings:
        cfg = dataclasses.replace(base, **setting)
        steps, wall, update, scores, curves = 0, 0.0, 0.0, [], []
        for seed in args.seeds:
            trainer = PPOTrainer(functools.partial(make_env, args.env, **env_kwargs), cfg, seed=seed)
            torch.manual_seed(seed)
            start, done, last, curve = time.perf_counter(), 0, None, []
            while done < args.steps:
                last = trainer.train(design, 45_000)
                done += last.steps
                update += last.update_time_s
                curve.append(last.score)
            wall += time.perf_counter() - start
            trainer.close()
            steps += done
            scores.append(last.score)
            curves.append(curve)
        row = {
            **{k: getattr(cfg, k) for k in keys},
            "seeds": args.seeds,
            "steps_per_seed": steps // len(args.seeds),
            "steps_per_s": steps / wall,
            "update_share": update / wall,
            "scores": scores,
            "score_mean": statistics.mean(scores),
            "score_std": statistics.pstdev(scores),
            "curve": [statistics.mean(trial) for trial in zip(*curves)],
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python {platform.python_version()}, "
        f"one torch thread; load average at the end {os.getloadavg()[0]:.2f}"
    )
    command = (
        f"python -m benchmarks.ppo_settings --env {args.env} --steps {args.steps} "
        f"--seeds {' '.join(map(str, args.seeds))} --backend {args.backend} --nthread {args.nthread}"
    )
    if args.settings is not SETTINGS:
        command += " --settings " + " ".join(f"'{json.dumps(setting)}'" for setting in args.settings)
    lines = [
        f"# PPO update settings on {args.env} (default design, {args.steps:,} steps per seed)",
        "",
        f"Machine: {machine}.",
        "",
        f"Produced by `{command}`; other settings from `conf/ppo/{args.env}.yaml`. Score: mean return of the "
        f"last 10 training episodes of the last 45k-step trial, mean ± std over {len(args.seeds)} seeds.",
        "",
        "| " + " | ".join(COLUMNS.get(k, k) for k in keys) + " | env steps / s | time in updates | score | per seed |",
        "|---" * (len(keys) + 4) + "|",
    ]
    for r in rows:
        lines.append(
            "| " + " | ".join(str(r[k]).lower() for k in keys) + " | "
            f"{r['steps_per_s']:,.0f} | {r['update_share']:.0%} | {r['score_mean']:.1f} ± {r['score_std']:.1f} | "
            f"{' / '.join(f'{x:.0f}' for x in r['scores'])} |"
        )
    lines += ["", "Score of each 45k-step trial, mean over seeds (a learning curve):", ""]
    for r in rows:
        lines.append(
            "- " + ", ".join(f"{k}={str(r[k]).lower()}" for k in keys) + ": " + " ".join(f"{x:.0f}" for x in r["curve"])
        )
    write_result(args.out, "\n".join(lines) + "\n", {"machine": machine, "command": command, "rows": rows})


if __name__ == "__main__":
    main()
