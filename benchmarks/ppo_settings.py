"""PPO update settings: throughput and learning, measured on one design.

Usage:
    python benchmarks/ppo_settings.py [--env hopper] [--steps 200000] [--backend batched]
                                      [--out benchmarks/results/ppo_settings]

Trains the env's default design with ``PPOTrainer`` for ``--steps`` env steps (in trials of 45k steps,
one policy) under several (epochs, minibatch, frames per batch) settings, starting from the env's
``conf/ppo/<env>.yaml``, and reports env steps per second, the share of time in PPO updates and the
mean return of the last training episodes. Writes ``<out>.json`` and ``<out>.md``.
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import platform
import time
from pathlib import Path

import torch

from benchmarks.throughput import ppo_config
from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = [
    {"epochs": 10, "minibatch_size": 256, "frames_per_batch": 2048},   # conf/ppo/mujoco.yaml
    {"epochs": 10, "minibatch_size": 1024, "frames_per_batch": 4096},
    {"epochs": 5, "minibatch_size": 1024, "frames_per_batch": 4096},
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="hopper")
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--backend", default="batched")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "ppo_settings"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = ppo_config(args.env)
    design = get_design_space(args.env).default
    rows = []
    for setting in SETTINGS:
        cfg = dataclasses.replace(base, **setting)
        trainer = PPOTrainer(functools.partial(make_env, args.env, backend=args.backend), cfg, seed=0)
        start, steps, update, last = time.perf_counter(), 0, 0.0, None
        while steps < args.steps:
            last = trainer.train(design, 45_000)
            steps += last.steps
            update += last.update_time_s
        wall = time.perf_counter() - start
        row = {**setting, "steps": steps, "steps_per_s": steps / wall, "update_share": update / wall,
               "final_score": last.score}
        rows.append(row)
        print(json.dumps(row), flush=True)
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python {platform.python_version()}, "
               f"one torch thread; load average at the end {os.getloadavg()[0]:.2f}")
    command = f"python -m benchmarks.ppo_settings --env {args.env} --steps {args.steps} --backend {args.backend}"
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps({"machine": machine, "command": command, "rows": rows}, indent=2) + "\n")
    lines = [f"# PPO update settings on {args.env} (default design, {args.steps:,} steps)", "", f"Machine: {machine}.", "",
             f"Produced by `{command}`; other settings from `conf/ppo/{args.env}.yaml`. Score: mean return of the "
             "last 10 training episodes of the last 45k-step trial (one seed: a rough learning signal).", "",
             "| epochs | minibatch | frames per batch | env steps / s | time in updates | score |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['epochs']} | {r['minibatch_size']} | {r['frames_per_batch']} | {r['steps_per_s']:,.0f} | "
                     f"{r['update_share']:.0%} | {r['final_score']:.1f} |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
