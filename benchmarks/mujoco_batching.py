"""How to batch MuJoCo sub-envs for TorchRL: throughput of four ways, Hopper, N=8.

Usage:
    python benchmarks/mujoco_batching.py [--env hopper] [--num-envs 8] [--frames 8000]
                                         [--repeats 3] [--out benchmarks/results/mujoco_batching.md]

Every variant simulates the same gymnasium ``Hopper-v5`` class on morphed
models (``ecode.envs.mujoco``), is driven by a ``torchrl.collectors.Collector``
with a random policy (``RandomPolicy`` of the action spec), ``frames_per_batch =
N * 100``, and reports collected frames per second (median and best of the
repeats; the repeats visit the variants in turn, so load from other work on
the machine spreads over all of them) and its construction time:

* ``MujocoDesignEnv`` — ecode's env: one process, the N gymnasium envs stepped
  in a loop, one design per sub-env possible; measured bare, and through
  ``make_env`` (with the ``DesignConditioning`` transform) with one design and
  with N different designs;
* ``SerialEnv`` of N ``GymWrapper`` (+ ``DoubleToFloat``, gymnasium ``TimeLimit``);
* ``GymWrapper(SyncVectorEnv)`` (+ ``DoubleToFloat``), ``autoreset_mode`` DISABLED and SAME_STEP;
* ``ParallelEnv`` of N ``GymWrapper`` workers, ``mp_start_method="fork"``.

A plain Python loop over N gymnasium envs (no TorchRL) gives the ceiling.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import time
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import torch
from torchrl.collectors import Collector
from torchrl.envs import DoubleToFloat, GymWrapper, ParallelEnv, SerialEnv, TransformedEnv
from torchrl.envs.utils import RandomPolicy

from ecode.envs import MujocoDesignEnv, get_design_space, make_env
from ecode.envs.mujoco import load_robot, morph_design
from ecode.envs.mujoco.gym_env import make_gym_env

warnings.filterwarnings("ignore", category=DeprecationWarning)


def gym_env(name: str, design=None):
    """One time-limited gymnasium env of the design (as the GymWrapper variants use)."""
    robot = load_robot(name)
    env = make_gym_env(morph_design(robot, design))
    return gymnasium.wrappers.TimeLimit(env, max_episode_steps=1000)


def wrapped(name: str):
    return TransformedEnv(GymWrapper(gym_env(name)), DoubleToFloat())


def sync_vector(name: str, n: int, mode: str):
    vec = gymnasium.vector.SyncVectorEnv(
        [functools.partial(gym_env, name) for _ in range(n)],
        autoreset_mode=getattr(gymnasium.vector.AutoresetMode, mode),
    )
    # with SAME_STEP, GymWrapper returns TransformedEnv(wrapper, VecGymEnvTransform)
    return TransformedEnv(GymWrapper(vec), DoubleToFloat())


def variants(name: str, n: int) -> dict:
    space = get_design_space(name)
    designs = space.sample(n, generator=torch.Generator().manual_seed(0))
    return {
        "MujocoDesignEnv, one design": lambda: MujocoDesignEnv(name, num_envs=n, seed=0),
        "make_env (MujocoDesignEnv + DesignConditioning), one design": lambda: make_env(name, num_envs=n, seed=0),
        "make_env (MujocoDesignEnv + DesignConditioning), N designs": lambda: make_env(
            name, design=designs, num_envs=n, seed=0
        ),
        "SerialEnv of N GymWrapper": lambda: SerialEnv(n, functools.partial(wrapped, name)),
        "GymWrapper(SyncVectorEnv), DISABLED": lambda: sync_vector(name, n, "DISABLED"),
        "GymWrapper(SyncVectorEnv), SAME_STEP": lambda: sync_vector(name, n, "SAME_STEP"),
        'ParallelEnv of N GymWrapper, "fork"': lambda: ParallelEnv(
            n, functools.partial(wrapped, name), mp_start_method="fork"
        ),
    }


def collect(make, n: int, frames: int) -> tuple[float, float, float]:
    """(construction + first reset seconds, frames per wall second, frames per CPU second
    of this process) of one collector run."""
    start = time.perf_counter()
    env = make()
    env.reset()
    built = time.perf_counter() - start
    collector = Collector(
        env,
        RandomPolicy(env.full_action_spec),
        frames_per_batch=n * 100,
        total_frames=frames,
        auto_register_policy_transforms=False,
    )
    count, tick, cpu = 0, time.perf_counter(), time.process_time()
    for batch in collector:
        count += batch.numel()
    rate = count / (time.perf_counter() - tick)
    cpu_rate = count / (time.process_time() - cpu)
    collector.shutdown()
    if not env.is_closed:
        env.close()
    return built, rate, cpu_rate


def raw_loop(name: str, n: int, frames: int) -> tuple[float, float]:
    envs = [gym_env(name) for _ in range(n)]
    rng = np.random.default_rng(0)
    for i, env in enumerate(envs):
        env.reset(seed=i)
    shape = envs[0].action_space.shape
    tick, cpu = time.perf_counter(), time.process_time()
    for _ in range(frames // n):
        for env in envs:
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, shape))
            if terminated or truncated:
                env.reset()
    return frames / (time.perf_counter() - tick), frames / (time.process_time() - cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="hopper")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--frames", type=int, default=8000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/mujoco_batching.md"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    n, frames = args.num_envs, args.frames
    makers = variants(args.env, n)
    runs: dict[str, list] = {label: [] for label in makers}
    ceilings = []
    for _ in range(args.repeats):
        for label, make in makers.items():
            runs[label].append(collect(make, n, frames))
        ceilings.append(raw_loop(args.env, n, frames))
    rows = [
        (
            label,
            statistics.median(r[1] for r in rs),
            max(r[1] for r in rs),
            # a ParallelEnv's work happens in its workers: this process's CPU time says nothing
            None if "ParallelEnv" in label else statistics.median(r[2] for r in rs),
            statistics.median(r[0] for r in rs),
        )
        for label, rs in runs.items()
    ]
    rows.append(
        (
            "plain loop over N gymnasium envs, no TorchRL (ceiling)",
            statistics.median(c[0] for c in ceilings),
            max(c[0] for c in ceilings),
            statistics.median(c[1] for c in ceilings),
            None,
        )
    )
    best_cpu = max(r[3] for r in rows[:-1] if r[3] is not None)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"# MuJoCo batching: {args.env}, N={n}, random policy through a TorchRL Collector",
        "",
        f"Machine: {platform.machine()}, {platform.system()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}, torch {torch.__version__}, gymnasium {gymnasium.__version__}; "
        f"1-min load average at the end {load:.2f} (other work shares the machine: compare ratios).",
        "",
        f"Produced by `python benchmarks/mujoco_batching.py --env {args.env} --num-envs {n} "
        f"--frames {frames} --repeats {args.repeats}`; {args.repeats} runs of {frames} frames each, "
        f"frames_per_batch = {n * 100}, one torch thread.",
        "",
        "Frames per CPU second (of this process) is the steadiest measure while other work shares "
        "the machine; wall-clock rates follow the load.",
        "",
        "| batching | frames / CPU s (median) | vs best | frames / wall s (median) | frames / wall s "
        "(best run) | build + reset (s) | one design per sub-env |",
        "|---|---|---|---|---|---|---|",
    ]
    per_env = {
        "SerialEnv": "yes",
        "ParallelEnv": "yes",
        "SyncVectorEnv": "yes (equal spaces)",
        "MujocoDesignEnv": "yes",
        "plain loop": "-",
    }
    for label, rate, top, cpu, built in rows:
        support = next(v for k, v in per_env.items() if k in label)
        cpu_cells = "- | -" if cpu is None else f"{cpu:,.0f} | {cpu / best_cpu:.2f}"
        built_cell = "-" if built is None else f"{built:.2f}"
        lines.append(f"| {label} | {cpu_cells} | {rate:,.0f} | {top:,.0f} | {built_cell} | {support} |")
    fastest = max((r for r in rows[:-1] if r[3] is not None), key=lambda r: r[3])[0]
    lines += [
        "",
        f"Cheapest per frame here: {fastest}.",
        "",
        "`make_env` uses `MujocoDesignEnv` for every design layout (one path, one design per "
        "sub-env). `GymWrapper(SyncVectorEnv)` in DISABLED mode is the closest alternative, but "
        "it refuses to step a done sub-env (`AssertionError` in gymnasium's `SyncVectorEnv.step`), "
        "which evaluation loops that keep stepping finished episodes do, and it would still need a "
        "subclass for `set_design` and the instability checks; SAME_STEP mode goes through "
        "torchrl's `VecGymEnvTransform`.",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
