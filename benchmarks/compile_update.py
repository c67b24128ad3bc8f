"""PPO with ``ppo.compile=true`` against eager: the update's speed, the compile's cost, end to end.

Usage:
    python -m benchmarks.compile_update [--envs cartpole hopper] [--steps 135168] [--repeats 3]
                                        [--out benchmarks/results/compile_update]

For each env, two shared-UPN ``PPOTrainer``s with the env's ``conf/ppo/<env>.yaml``
settings and the same seed, one eager and one with ``compile=True``, train the
default design for ``--steps`` env steps per trial, ``--repeats`` trials each,
alternating (eager, compiled, eager, ...) so that both see the same machine
load. The first compiled trial holds the compile; it is reported apart. Per
trial: wall time, update time, env steps/s, update ms per minibatch step and
the final training score (the two paths draw the same batches but round
differently, so scores drift apart slowly).

Writes ``<out>.json`` and ``<out>.md``.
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
from benchmarks.throughput import make_env_kwargs, minibatch_steps, ppo_config
from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["cartpole", "hopper"])
    parser.add_argument("--steps", type=int, default=135_168)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "compile_update"))
    args = parser.parse_args()
    if args.repeats < 2:  # the first compiled trial holds the compile: warm figures need a second
        parser.error(f"--repeats {args.repeats} is invalid: at least 2 (the first compiled trial holds the compile)")
    torch.set_num_threads(1)
    rows = []
    for env in args.envs:
        env_fn = functools.partial(make_env, env, **make_env_kwargs(env, nthread=2))
        design = get_design_space(env).default
        base = ppo_config(env)
        trainers = {
            name: PPOTrainer(env_fn, dataclasses.replace(base, compile=name == "compiled"), seed=0)
            for name in ("eager", "compiled")
        }
        for repeat in range(args.repeats):
            for name, trainer in trainers.items():
                tick = time.perf_counter()
                result = trainer.train(design, args.steps)
                wall = time.perf_counter() - tick
                row = {
                    "env": env,
                    "mode": name,
                    "trial": repeat,
                    "wall_s": wall,
                    "update_s": result.update_time_s,
                    "steps": result.steps,
                    "steps_per_s": result.steps / wall,
                    "update_ms_per_minibatch": 1e3 * result.update_time_s / minibatch_steps(trainer.config, result),
                    "score": result.score,
                }
                rows.append(row)
                print(json.dumps(row), flush=True)
    summary = []
    for env in args.envs:
        warm = {
            m: [r for r in rows if r["env"] == env and r["mode"] == m and r["trial"] > 0] for m in ("eager", "compiled")
        }
        first = next(r for r in rows if r["env"] == env and r["mode"] == "compiled" and r["trial"] == 0)
        eager_first = next(r for r in rows if r["env"] == env and r["mode"] == "eager" and r["trial"] == 0)

        def mean(m, key):
            return statistics.fmean(r[key] for r in warm[m])

        summary.append(
            {
                "env": env,
                "eager_update_ms": mean("eager", "update_ms_per_minibatch"),
                "compiled_update_ms": mean("compiled", "update_ms_per_minibatch"),
                "eager_steps_per_s": mean("eager", "steps_per_s"),
                "compiled_steps_per_s": mean("compiled", "steps_per_s"),
                "compile_overhead_s": first["wall_s"] - eager_first["wall_s"],
            }
        )
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    lines = [
        "# ppo.compile against eager",
        "",
        f"`python -m benchmarks.compile_update "
        f"--envs {' '.join(args.envs)} --steps {args.steps} --repeats {args.repeats}` on {machine}, "
        "1 torch thread. Warm trials only (the first compiled trial holds the compile).",
        "",
        "| env | update ms / minibatch, eager | compiled | speed-up | env steps/s, eager | compiled | "
        "speed-up | compile overhead (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        lines.append(
            f"| {s['env']} | {s['eager_update_ms']:.2f} | {s['compiled_update_ms']:.2f} | "
            f"{s['eager_update_ms'] / s['compiled_update_ms']:.2f}x | {s['eager_steps_per_s']:,.0f} | "
            f"{s['compiled_steps_per_s']:,.0f} | {s['compiled_steps_per_s'] / s['eager_steps_per_s']:.2f}x | "
            f"{s['compile_overhead_s']:.1f} |"
        )
    lines += [
        "",
        "Every trial:",
        "",
        "| env | mode | trial | wall s | update s | steps/s | update ms/minibatch | score |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['mode']} | {r['trial']} | {r['wall_s']:.1f} | {r['update_s']:.1f} | "
            f"{r['steps_per_s']:,.0f} | {r['update_ms_per_minibatch']:.2f} | {r['score']:.1f} |"
        )
    write_result(
        args.out, "\n".join(lines) + "\n", {"machine": machine, "args": vars(args), "summary": summary, "trials": rows}
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
