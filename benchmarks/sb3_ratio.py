"""ecode's end-to-end PPO with each env's defaults against Stable-Baselines3 PPO, measured in alternation.

Usage:
    python -m benchmarks.sb3_ratio [--envs hopper] [--pairs 5] [--ppo-steps 135168] [--sb3-steps 20000]
                                   [--out benchmarks/results/sb3_ratio]

``benchmarks/throughput.py`` times SB3 once, minutes after ecode's trial, and this VM's speed drifts by up to
2x within minutes (``benchmarks/results/throughput_drift/``). So here each pair times ecode's trial (the env's
defaults, what ``python -m ecode.train env=<env>`` runs, measured after a first trial of the same shapes
that holds the compile and starts the collector) and then SB3 right after it. Each pair's ratio compares
the two runs under about the same machine speed. The script reports every pair and the median ratio.

Each pair also times the same trial as sequential PPO on one core (``ppo.overlap=false``, ``env.nthread=1``,
one torch thread), between the two. That trial's time per env step is all the CPU work a step of these
settings needs (physics, policy, update), done on one core; twice its rate is the most that any split of that
work over two cores could reach, and its multiple of SB3 is a ceiling on ecode's (overlap only adds work:
the weights and batches it moves between processes).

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

import torch

from benchmarks import write_result
from benchmarks.throughput import GYM_IDS, ROOT, default_settings, make_env_kwargs, ppo_config, sb3_rate
from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["hopper"], choices=sorted(GYM_IDS))
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument(
        "--ppo-steps",
        type=int,
        default=135_168,
        help="steps of each ecode trial (default: ECoDe's largest trial at 2.13M, 27 units)",
    )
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
        # the same work on one core: sequential PPO, one physics thread
        one_core = PPOTrainer(
            functools.partial(make_env, env, **make_env_kwargs(env, nthread=1)),
            ppo_config(env, sequential=True),
            seed=0,
        )
        design = get_design_space(env).default
        for t in (trainer, one_core):
            t.train(design, args.ppo_steps)  # the compile, the collector process's start
        for pair in range(args.pairs):
            ecode = _rate(trainer.train(design, args.ppo_steps))
            alone = one_core.train(design, args.ppo_steps)
            sequential = _rate(alone)
            sb3 = sb3_rate(GYM_IDS[env], args.sb3_steps)
            row = {
                "env": env,
                "pair": pair,
                "ecode": ecode,
                "sb3": sb3,
                "ratio": ecode / sb3,
                "one_core": sequential,
                "ceiling": 2 * sequential,
                "ceiling_ratio": 2 * sequential / sb3,
                "one_core_update_us": 1e6 * alone.update_time_s / alone.steps,
                "one_core_collect_us": 1e6 * (alone.wall_time_s - alone.update_time_s) / alone.steps,
                "settings": {
                    "overlap": cfg.overlap,
                    "overlap_refresh": cfg.overlap_refresh,
                    "nthread": kwargs.get("nthread"),
                },
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
        trainer.close()
        one_core.close()

    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python {platform.python_version()}, "
        f"torch {torch.__version__}, one torch thread; load average at the end {os.getloadavg()[0]:.2f}"
    )
    command = (
        f"python -m benchmarks.sb3_ratio --envs {' '.join(args.envs)} --pairs {args.pairs} "
        f"--ppo-steps {args.ppo_steps} --sb3-steps {args.sb3_steps}"
    )
    lines = [
        "# ecode PPO (each env's defaults) against Stable-Baselines3 PPO, in alternation",
        "",
        f"Machine: {machine}.",
        "",
        f"Produced by `{command}` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}).",
        "",
        "Each pair: one ecode trial of the env's default design with its default settings, the same trial "
        "as sequential PPO on one core (one physics thread, one torch thread), then one SB3 run (MlpPolicy, "
        "1 env, its defaults). Env steps per second. The 2-core ceiling is twice the one-core rate: the "
        "most any split of that work over two cores could reach. Its CPU time per env step splits into "
        "collection (physics, policy, bookkeeping) and update (advantages and minibatch steps), in µs.",
        "",
        "| env | settings | pair | ecode PPO | one core, sequential (collect + update µs per step) "
        "| 2-core ceiling | SB3 PPO | ecode / SB3 | ceiling / SB3 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        s = r["settings"]
        lines.append(
            f"| {r['env']} | overlap {s['overlap']}, refresh {s['overlap_refresh']}, nthread {s['nthread']} | "
            f"{r['pair']} | {r['ecode']:,.0f} | {r['one_core']:,.0f} ({r['one_core_collect_us']:.1f} + "
            f"{r['one_core_update_us']:.1f}) | {r['ceiling']:,.0f} | "
            f"{r['sb3']:,.0f} | {r['ratio']:.2f} | {r['ceiling_ratio']:.2f} |"
        )
    lines += [
        "",
        "| env | median ecode PPO | median 2-core ceiling | median SB3 PPO | median ecode / SB3 "
        "| range of ecode / SB3 | median ceiling / SB3 | range of ceiling / SB3 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for env in args.envs:
        env_rows = [r for r in rows if r["env"] == env]
        ratios, ceilings = [r["ratio"] for r in env_rows], [r["ceiling_ratio"] for r in env_rows]
        lines.append(
            f"| {env} | {statistics.median(r['ecode'] for r in env_rows):,.0f} | "
            f"{statistics.median(r['ceiling'] for r in env_rows):,.0f} | "
            f"{statistics.median(r['sb3'] for r in env_rows):,.0f} | {statistics.median(ratios):.2f} | "
            f"{min(ratios):.2f}-{max(ratios):.2f} | {statistics.median(ceilings):.2f} | "
            f"{min(ceilings):.2f}-{max(ceilings):.2f} |"
        )
    write_result(args.out, "\n".join(lines) + "\n", {"machine": machine, "command": command, "rows": rows})


def _rate(result) -> float:
    """A trial's env steps per second of wall time."""
    return result.steps / result.wall_time_s


if __name__ == "__main__":
    main()
