"""PPO speed against torch's intra-op thread count: why ecode runs on one torch thread.

Usage:
    python -m benchmarks.torch_threads [--envs cartpole hopper] [--steps 45000] [--threads 1 2] [--repeats 2]
                                       [--out benchmarks/results/torch_threads]

Runs one PPO trial of ``--steps`` on each env's default design (its ``conf/ppo/<env>.yaml`` settings,
``ppo.compile=false`` so no compile is timed, MuJoCo on the batched backend with one physics thread) under
each torch thread count, alternating the counts ``--repeats`` times, and reports the best rate of each.
``python -m ecode.train`` sets ``torch_threads: 1``; a script that builds ``PPOTrainer`` itself gets
torch's default (one thread per core) unless it calls ``torch.set_num_threads``. The load average is
printed: the gap depends on what else the machine runs. Writes ``<out>.json`` and ``<out>.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import warnings
from pathlib import Path

import torch

from benchmarks import write_result
from benchmarks.throughput import make_env_kwargs, ppo_config, ppo_rate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["cartpole", "hopper"])
    parser.add_argument("--steps", type=int, default=45_000)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, os.cpu_count()])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "torch_threads"))
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="torch uses")  # PPOTrainer's own warning about this
    load_start = os.getloadavg()[0]
    rows = []
    for env in args.envs:
        cfg = dataclasses.replace(ppo_config(env), compile=False, overlap=False)
        kwargs = make_env_kwargs(env, nthread=1)
        best = {n: 0.0 for n in args.threads}
        for _ in range(args.repeats):
            for n in args.threads:
                torch.set_num_threads(n)
                best[n] = max(best[n], ppo_rate(env, cfg, args.steps, kwargs)["ppo"])
        rows.append({"env": env, "steps_per_s": {str(n): rate for n, rate in best.items()}})
        print(env, {n: round(r) for n, r in best.items()}, flush=True)
    load_end = os.getloadavg()[0]
    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python {platform.python_version()}, "
        f"torch {torch.__version__}; load average {load_start:.2f} at the start, {load_end:.2f} at the end"
    )
    command = "python -m benchmarks.torch_threads " + " ".join(
        [
            f"--envs {' '.join(args.envs)}",
            f"--steps {args.steps}",
            f"--threads {' '.join(map(str, args.threads))}",
            f"--repeats {args.repeats}",
        ]
    )
    head = " | ".join(f"{n} thread{'s' * (n > 1)}" for n in args.threads)
    lines = [
        "# PPO env steps/s against torch threads\n",
        f"Machine: {machine}.\n",
        f"Produced by `{command}`.\n",
        f"| env | {head} | {args.threads[0]} against {args.threads[-1]} |",
        "|---" * (len(args.threads) + 2) + "|",
    ]
    for row in rows:
        rates = [row["steps_per_s"][str(n)] for n in args.threads]
        lines.append(
            f"| {row['env']} | " + " | ".join(f"{r:,.0f}" for r in rates) + f" | {rates[0] / rates[-1]:.2f}× |"
        )
    write_result(args.out, "\n".join(lines) + "\n", {"machine": machine, "command": command, "rows": rows})


if __name__ == "__main__":
    main()
