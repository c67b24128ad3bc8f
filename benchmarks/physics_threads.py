"""Physics throughput of the batched MuJoCo backend against its thread count (``env.nthread``).

Usage:
    python -m benchmarks.physics_threads [--envs hopper humanoid] [--num-envs 64] [--steps 200] [--repeats 5]
                                         [--out benchmarks/results/physics_threads]

Each env steps ``--num-envs`` sub-envs of its default design under uniform random actions (auto-reset on), for
``--steps`` batched steps, once per thread count from 1 to the cores this process may use
(:func:`ecode.cores.available_cores`); the repeats visit the thread counts in turn, so that load
from other work spreads over all of them. It reports sub-env steps per wall second (median of the repeats) and
the speed-up over one thread: the scaling curve of ``env.nthread``, which ``env.nthread=auto`` takes to the last
point.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import torch

from ecode.cores import available_cores
from ecode.envs import make_env


def steps_per_second(env_name: str, num_envs: int, nthread: int, steps: int, seed: int = 0) -> float:
    """Sub-env steps per wall second of ``steps`` random-action steps (after one warm-up step)."""
    env = make_env(env_name, num_envs=num_envs, seed=seed, backend="batched", nthread=nthread).base_env
    generator = torch.Generator().manual_seed(seed)
    low, high = env.action_spec.space.low, env.action_spec.space.high
    actions = [low + (high - low) * torch.rand(env.action_spec.shape, generator=generator) for _ in range(steps)]
    td = env.reset()
    td = env.step_and_maybe_reset(td.set("action", actions[0]))[1]
    started = time.perf_counter()
    for action in actions:
        td = env.step_and_maybe_reset(td.set("action", action))[1]
    elapsed = time.perf_counter() - started
    env.close()
    return num_envs * steps / elapsed


def measure(envs: list[str], num_envs: int, steps: int, repeats: int) -> list[dict]:
    threads = list(range(1, available_cores() + 1))
    rows = []
    for env_name in envs:
        rates: dict[int, list[float]] = {n: [] for n in threads}
        for _ in range(repeats):
            for n in threads:
                rates[n].append(steps_per_second(env_name, num_envs, n, steps))
        one = statistics.median(rates[1])
        for n in threads:
            median = statistics.median(rates[n])
            rows.append({"env": env_name, "nthread": n, "steps_per_s": median, "speedup": median / one})
    return rows


def markdown(rows: list[dict], args, command: str) -> str:
    lines = [
        "# Physics throughput against env.nthread (batched backend)",
        "",
        f"Produced by `{command}`: {args.num_envs} sub-envs of each env's default design, random actions, "
        f"{args.steps} batched steps per measurement, median of {args.repeats} (thread counts visited in turn).",
        "",
        f"Machine: {platform.machine()}, {platform.system()}, {available_cores()} usable cores, Python "
        f"{platform.python_version()}, torch {torch.__version__}.",
        "",
        "| env | env.nthread | sub-env steps / s | speed-up over 1 thread |",
        "|---|---|---|---|",
    ]
    for row in rows:
        lines.append(f"| {row['env']} | {row['nthread']} | {row['steps_per_s']:,.0f} | {row['speedup']:.2f}x |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", nargs="+", default=["hopper", "humanoid"])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="benchmarks/results/physics_threads")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rows = measure(args.envs, args.num_envs, args.steps, args.repeats)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m benchmarks.physics_threads " + " ".join(argv if argv is not None else sys.argv[1:])
    (out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    (out / "index.md").write_text(markdown(rows, args, command.strip()))
    print(markdown(rows, args, command.strip()))


if __name__ == "__main__":
    main()
