"""ecode's end-to-end PPO with each env's defaults against Stable-Baselines3 PPO, measured in alternation.

Usage:
    python -m benchmarks.sb3_ratio [--envs hopper] [--pairs 5] [--ppo-steps 135168] [--sb3-steps 20000]
                                   [--out benchmarks/results/sb3_ratio]

``benchmarks/throughput.py`` times SB3 once, minutes after ecode's trial, and this VM's speed drifts by up to
2x within minutes (``benchmarks/results/throughput_drift/``). So here each pair times ecode's trial (the env's
defaults, what ``python -m ecode.train env=<env>`` runs, measured after a first trial of the same shapes
that holds the compile and starts the collector) and then SB3 right after it. Each pair's ratio compares
the two runs under about the same machine speed. The script reports every pair and the median ratio.

Needs the ``bench`` extra (``pip install -e ".[bench]"``).
"""
from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import os
import platform
import statistics
import time
from pathlib import Path

import torch

from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer

from benchmarks.throughput import GYM_IDS, ROOT, default_settings, sb3_rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["hopper"], choices=sorted(GYM_IDS))
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument("--ppo-steps", type=int, default=135_168,
                        help="steps of each ecode trial (default: ECoDe's largest trial at 2.13M, 27 units)")
    parser.add_argument("--sb3-steps", type=int, default=20_000, help="total_timesteps of each SB3 run")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sb3_ratio"))
    args = parser.parse_args()
    if args.pairs < 1:
        parser.error(f"--pairs {args.pairs} is invalid: at least 1")
    if importlib.util.find_spec("stable_baselines3") is None:
        parser.error("stable-baselines3 is not installed: pip install -e '.[bench]'")
    torch.set_num_threads(1)

    rows = []
    for env in args.envs:
        cfg, kwargs = default_settings(env)
        trainer = PPOTrainer(functools.partial(make_env, env, **kwargs), cfg, seed=0)
        design = get_design_space(env).default
        trainer.train(design, args.ppo_steps)  # the compile, the collector process's start
        for pair in range(args.pairs):
            result = trainer.train(design, args.ppo_steps)
            ecode = result.steps / result.wall_time_s
            sb3 = sb3_rate(GYM_IDS[env], args.sb3_steps)
            row = {"env": env, "pair": pair, "ecode": ecode, "sb3": sb3, "ratio": ecode / sb3,
                   "settings": {"overlap": cfg.overlap, "overlap_refresh": cfg.overlap_refresh,
                                "nthread": kwargs.get("nthread")}}
            rows.append(row)
            print(json.dumps(row), flush=True)
        trainer.close()

    machine = (f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python {platform.python_version()}, "
               f"torch {torch.__version__}, one torch thread; load average at the end {os.getloadavg()[0]:.2f}")
    command = (f"python -m benchmarks.sb3_ratio --envs {' '.join(args.envs)} --pairs {args.pairs} "
               f"--ppo-steps {args.ppo_steps} --sb3-steps {args.sb3_steps}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"machine": machine, "command": command, "rows": rows}, indent=2)
                                        + "\n")
    lines = ["# ecode PPO (each env's defaults) against Stable-Baselines3 PPO, in alternation", "",
             f"Machine: {machine}.", "", f"Produced by `{command}` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}).",
             "", "Each pair: one ecode trial of the env's default design with its default settings, then one SB3 run "
             "(MlpPolicy, 1 env, its defaults) right after it. Env steps per second.", "",
             "| env | settings | pair | ecode PPO | SB3 PPO | ecode / SB3 |", "|---|---|---|---|---|---|"]
    for r in rows:
        s = r["settings"]
        lines.append(f"| {r['env']} | overlap {s['overlap']}, refresh {s['overlap_refresh']}, nthread {s['nthread']} | "
                     f"{r['pair']} | {r['ecode']:,.0f} | {r['sb3']:,.0f} | {r['ratio']:.2f} |")
    lines += ["", "| env | median ecode PPO | median SB3 PPO | median ecode / SB3 | range of ecode / SB3 |",
              "|---|---|---|---|---|"]
    for env in args.envs:
        env_rows = [r for r in rows if r["env"] == env]
        ratios = [r["ratio"] for r in env_rows]
        lines.append(f"| {env} | {statistics.median(r['ecode'] for r in env_rows):,.0f} | "
                     f"{statistics.median(r['sb3'] for r in env_rows):,.0f} | {statistics.median(ratios):.2f} | "
                     f"{min(ratios):.2f}-{max(ratios):.2f} |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
