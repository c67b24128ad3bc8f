"""Physics threads beside a busy core: sub-envs drawn one by one against fixed halves.

Usage:
    python benchmarks/physics_thread_sharing.py [--envs hopper walker2d ant humanoid] [--batches 20]
                                                [--repeats 4] [--out benchmarks/results/physics_thread_sharing]

With ``ppo.overlap=true`` the collector process steps the physics on ``env.nthread=2`` threads while the PPO
update keeps one of the two cores busy. ``BatchedMujocoEnv`` lets each thread take the next sub-env not yet
stepped; before, each thread had a fixed half, so every step waited for the half whose thread shared its core
with the update. This measures ecode's ``FastCollector`` (64 sub-envs, 32-step rollouts: a 2048-frame batch,
the default design, a fresh UPN) both ways, on an idle machine and beside a second process that runs PPO-sized
minibatch steps (a 3x64 MLP's forward and backward on 256 samples, one torch thread) all the time, as the update
does. The repeats visit the four cases in turn; each figure is the median over them of collected env steps
per second.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import statistics
import time
from pathlib import Path

import torch

from ecode.envs import make_env
from ecode.upn import make_upn
from ecode.upn.collector import FastCollector


def busy_update(stop) -> None:
    """A stand-in for the PPO update: minibatch steps of a 3x64 MLP until ``stop`` is set."""
    torch.set_num_threads(1)
    net = torch.nn.Sequential(
        torch.nn.Linear(20, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 7),
    )
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    x = torch.randn(256, 20)
    while not stop.is_set():
        opt.zero_grad()
        net(x).square().mean().backward()
        opt.step()


def fixed_halves(env) -> None:
    """Makes ``env``'s batched base step a fixed half of the sub-envs on each of its two threads (the old way)."""
    base = env.base_env
    n = base.num_envs

    def step_physics(action):
        other = base._pool.submit(base._simulate, range(n // 2, n), action)
        base._simulate(range(n // 2), action)
        other.result()

    base._step_physics = step_physics


def rate(batches, count: int) -> float:
    start = time.perf_counter()
    for _ in range(count):
        next(batches)
    return count * 2048 / (time.perf_counter() - start)


def measure(name: str, count: int, repeats: int) -> dict[str, float]:
    torch.set_num_threads(1)
    collectors = {}
    for mode in ("drawn", "halves"):
        env = make_env(name, num_envs=64, seed=0, backend="batched", nthread=2)
        if mode == "halves":
            fixed_halves(env)
        actor, _ = make_upn(env.observation_spec, env.action_spec, normalize_observations=True)
        collectors[mode] = iter(FastCollector(env, actor, rollout_length=32, iterations=10**9))
        next(collectors[mode])
    ctx = mp.get_context("spawn")
    rates: dict[str, list[float]] = {f"{mode}, {load}": [] for load in ("idle", "busy core") for mode in collectors}
    for _ in range(repeats):
        for load in ("idle", "busy core"):
            stop = ctx.Event()
            worker = ctx.Process(target=busy_update, args=(stop,)) if load == "busy core" else None
            if worker is not None:
                worker.start()
                time.sleep(1.0)  # let it start its loop
            for mode, batches in collectors.items():
                rates[f"{mode}, {load}"].append(rate(batches, count))
            if worker is not None:
                stop.set()
                worker.join()
    return {case: statistics.median(values) for case, values in rates.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["hopper", "walker2d", "ant", "humanoid"])
    parser.add_argument("--batches", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--out", default="benchmarks/results/physics_thread_sharing")
    args = parser.parse_args()
    results = {name: measure(name, args.batches, args.repeats) for name in args.envs}
    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python "
        f"{platform.python_version()}, torch {torch.__version__}; load average at the end "
        f"{os.getloadavg()[0]:.2f}"
    )
    command = "python benchmarks/physics_thread_sharing.py " + " ".join(
        [f"--envs {' '.join(args.envs)}", f"--batches {args.batches}", f"--repeats {args.repeats}"]
    )
    lines = [
        "# Physics threads: sub-envs drawn one by one against fixed halves",
        "",
        f"Machine: {machine}.",
        "",
        f"Produced by `{command}`.",
        "",
        "FastCollector env steps per second (64 sub-envs, `nthread=2`), median of the repeats; "
        '"busy core": a second process runs PPO-sized minibatch steps all the time.',
        "",
        "| env | drawn, idle | halves, idle | drawn, busy core | halves, busy core | drawn / halves, busy core |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        lines.append(
            f"| {name} | {r['drawn, idle']:,.0f} | {r['halves, idle']:,.0f} | {r['drawn, busy core']:,.0f} "
            f"| {r['halves, busy core']:,.0f} | {r['drawn, busy core'] / r['halves, busy core']:.2f} |"
        )
    out = Path(args.out)
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(
        json.dumps({"machine": machine, "command": command, "results": results}, indent=2) + "\n"
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
