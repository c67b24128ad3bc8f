"""MuJoCo backends: gymnasium env objects vs the native batched env, through a TorchRL Collector.

Usage:
    python benchmarks/mujoco_backends.py [--envs hopper walker2d ant humanoid] [--num-envs 16 64]
                                         [--batches 4] [--repeats 3] [--physics-steps 100]
                                         [--load-note "..."] [--out benchmarks/results/mujoco_backends.md]

For each robot and N: ``make_env(name, num_envs=N, seed=0, backend=...)`` (the
trainer's path: ``DesignConditioning`` included, default design), with
``backend="gymnasium"``, ``"batched"`` and ``"batched"`` with ``nthread=2``, driven by a
``torchrl.collectors.Collector`` with ``RandomPolicy`` of the action spec,
``frames_per_batch = N * 50``, ``--batches`` batches per run; collected frames
per second, wall-clock and per CPU second of this process, median over the
repeats (the repeats visit the variants in turn, so the load of other work
spreads over all of them). Episodes end as the random policy falls, so the
collector's partial resets are part of the cost.

Physics alone, for reference (env steps per second, N sub-envs, random
controls, no observations): a loop of ``mujoco.mj_step(model, data,
nstep=frame_skip)`` over N ``MjData`` (what the batched env runs; with
``mj_rnePostConstraint`` for Ant and Humanoid, whose observations read
``cfrc_ext``), ``mujoco.rollout.Rollout(nthread=2)`` (persistent thread pool,
states in and out) and, where installed, ``mujoco.batch.Batch`` with 1 and 2
threads.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
import warnings
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs.utils import RandomPolicy

from ecode.envs import make_env
from ecode.envs.mujoco import load_robot, morph_design

warnings.filterwarnings("ignore", category=DeprecationWarning)

#: (label, make_env kwargs)
VARIANTS = (
    ("gymnasium", {}),
    ("batched", {"backend": "batched"}),
    ("batched, nthread=2", {"backend": "batched", "nthread": 2}),
)
FRAME_SKIP = {"Hopper-v5": 4, "Walker2d-v5": 4, "Ant-v5": 5, "Humanoid-v5": 5}
POST = {"Ant-v5", "Humanoid-v5"}  # observations read cfrc_ext: mj_rnePostConstraint after the step
LOOP = "mj_step loop (the batched env's)"

NOTES = [
    "Reading:",
    "",
    '* `backend="batched"` runs the physics row\'s `mj_step` loop, copies the fields it needs into '
    "stacked arrays and computes observations, rewards and terminations with numpy; "
    '"batched / physics" is its bare `env.step` rate over the loop\'s. Through the Collector, '
    "TorchRL's per-step work (policy `spec.rand`, `step_mdp`, the partial reset that a random policy "
    "triggers on nearly every step: ~1-2 ms per step in a profile) is the same for every backend and "
    "caps the gain; a trained policy resets less often.",
    "* `nthread=2` splits the sub-envs between the caller and a persistent thread (`mj_step` releases "
    "the GIL): faster when a second core is free, slower when other processes keep both cores busy "
    "(measured with two other benchmark processes running: 2 Python threads over 64 Hopper `MjData` "
    "~9.7k against ~13.5k env steps/s on one). So it is off by default.",
    "* Physics engines: on one thread the `mj_step` loop and `mujoco.batch.Batch(nthread=1)` are "
    "within noise; `mujoco.rollout` pays for copying states in and out. The batched env keeps one "
    "`MjData` per sub-env (warning counters, derived fields such as `cinert`/`cvel`/`qfrc_actuator`) "
    "and runs `mj_rnePostConstraint` after the step as gymnasium does, which Ant's and Humanoid's "
    "`cfrc_ext` observation and contact cost need: neither `mujoco.rollout` nor `mujoco.batch` runs it "
    "(so their Ant/Humanoid rows are not like for like: the loop's include it). A 2-thread pool's wall "
    "rate above its CPU rate means both threads got a core.",
]


def collect(name: str, n: int, kwargs: dict, batches: int) -> tuple[float, float]:
    env = make_env(name, num_envs=n, seed=0, **kwargs)
    fpb = n * 50
    collector = Collector(
        env,
        RandomPolicy(env.full_action_spec),
        frames_per_batch=fpb,
        total_frames=fpb * (batches + 1),
        auto_register_policy_transforms=False,
    )
    it = iter(collector)
    next(it)  # warm-up batch, not timed
    count, tick, cpu = 0, time.perf_counter(), time.process_time()
    for data in it:
        count += data.numel()
    wall, cpu = time.perf_counter() - tick, time.process_time() - cpu
    collector.shutdown()
    env.close()
    return count / wall, count / cpu


def env_steps(name: str, n: int, kwargs: dict, steps: int) -> tuple[float, float]:
    """Bare ``env.step`` of the base env (no collector, no resets: never terminates)."""
    env = make_env(name, num_envs=n, seed=0, terminate_when_unhealthy=False, **kwargs).base_env
    env.reset()
    td = TensorDict({"action": env.action_spec.rand()}, batch_size=env.batch_size)
    rate = _timed(lambda: env.step(td), steps, n)
    env.close()
    return rate


def _timed(fn, steps: int, n: int) -> tuple[float, float]:
    fn()
    tick, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        fn()
    return n * steps / (time.perf_counter() - tick), n * steps / (time.process_time() - cpu)


def physics(name: str, n: int, steps: int) -> dict[str, tuple[float, float]]:
    robot = load_robot(name)
    morphed = morph_design(robot)
    model, fs, post = morphed.model, FRAME_SKIP[robot.env_id], robot.env_id in POST
    rng = np.random.default_rng(0)
    low, high = model.actuator_ctrlrange.T
    ctrl = rng.uniform(low, high, (n, model.nu))
    datas = [mujoco.MjData(model) for _ in range(n)]
    for d in datas:
        d.qpos[:] = morphed.init_qpos
        mujoco.mj_forward(model, d)

    def loop():
        for i, d in enumerate(datas):
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(model, d, nstep=fs)
            if post:
                mujoco.mj_rnePostConstraint(model, d)

    out = {"mj_step loop (the batched env's)": _timed(loop, steps, n)}
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty((n, mujoco.mj_stateSize(model, spec)))
    for i, d in enumerate(datas):
        mujoco.mj_getState(model, d, state[i], spec)
    runner = mj_rollout.Rollout(nthread=2)
    scratch = [mujoco.MjData(model) for _ in range(2)]
    controls = np.repeat(ctrl[:, None], fs, axis=1)
    states = np.empty((n, fs, state.shape[1]))
    sensors = np.empty((n, fs, model.nsensordata))

    def rollout():
        runner.rollout([model] * n, scratch, state, controls, nstep=fs, state=states, sensordata=sensors)
        state[:] = states[:, -1]

    out["mujoco.rollout.Rollout(nthread=2)"] = _timed(rollout, steps, n)
    try:
        from mujoco import batch
    except ImportError:
        return out
    for nthread in (1, 2):
        b = batch.Batch(model, nsim=n, nthread=nthread)
        b.reset()
        b.bind("qpos")[:] = morphed.init_qpos
        b.forward()
        bound = b.bind("ctrl")

        def step_batch():
            bound[:] = ctrl
            b.step(nstep=fs)

        out[f"mujoco.batch.Batch(nthread={nthread})"] = _timed(step_batch, steps, n)
    return out


def _medians(runs: list[tuple[float, float]]) -> tuple[float, float]:
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def _table(title: str, rows: dict, labels, extra=None) -> list[str]:
    """Rows ``{(env, N): {label: (wall, cpu)}}`` as CPU and wall rates with speed-ups over the first label."""
    first = labels[0]
    head = " | ".join(f"{label} CPU / wall" for label in labels)
    ups = " | ".join(f"{label} vs {first} (CPU, wall)" for label in labels[1:])
    cols = 2 + len(labels) + len(labels) - 1 + (1 if extra else 0)
    lines = [title, "", f"| env | N | {head} | {ups} |" + (f" {extra[0]} |" if extra else ""), "|" + "---|" * cols]
    for (name, n), rates in rows.items():
        cells = " | ".join(f"{rates[label][1]:,.0f} / {rates[label][0]:,.0f}" for label in labels)
        speed = " | ".join(
            f"{rates[label][1] / rates[first][1]:.2f}, {rates[label][0] / rates[first][0]:.2f}" for label in labels[1:]
        )
        line = f"| {name} | {n} | {cells} | {speed} |"
        if extra:
            line += f" {extra[1](name, n, rates)} |"
        lines.append(line)
    return lines + [""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["hopper", "walker2d", "ant", "humanoid"])
    parser.add_argument("--num-envs", nargs="+", type=int, default=[16, 64])
    parser.add_argument("--batches", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--physics-steps", type=int, default=100)
    parser.add_argument("--load-note", default="", help="what else ran on the machine meanwhile")
    parser.add_argument("--out", default="benchmarks/results/mujoco_backends.md")
    args = parser.parse_args()
    torch.set_num_threads(1)
    load_start = os.getloadavg()[0]

    # every repeat visits every measurement in turn, so the varying load of
    # other work spreads over all of them; medians over the repeats
    coll: dict[tuple, dict[str, list]] = {}
    bare: dict[tuple, dict[str, list]] = {}
    phys: dict[tuple, dict[str, list]] = {}
    for _ in range(args.repeats):
        for name in args.envs:
            for n in args.num_envs:
                key = (name, n)
                for label, kwargs in VARIANTS:
                    coll.setdefault(key, {}).setdefault(label, []).append(collect(name, n, kwargs, args.batches))
                    bare.setdefault(key, {}).setdefault(label, []).append(
                        env_steps(name, n, kwargs, args.physics_steps)
                    )
                for kind, rate in physics(name, n, args.physics_steps).items():
                    phys.setdefault(key, {}).setdefault(kind, []).append(rate)
                print(name, n, {label: round(coll[key][label][-1][1]) for label, _ in VARIANTS}, flush=True)
    coll = {k: {label: _medians(v) for label, v in d.items()} for k, d in coll.items()}
    bare = {k: {label: _medians(v) for label, v in d.items()} for k, d in bare.items()}
    phys = {k: {kind: _medians(v) for kind, v in d.items()} for k, d in phys.items()}
    labels = [label for label, _ in VARIANTS]
    kinds = list(next(iter(phys.values())))

    load_end = os.getloadavg()[0]
    note = f" {args.load_note}" if args.load_note else ""
    lines = [
        "# MuJoCo backends: gymnasium env objects vs native batched, random policy through a TorchRL Collector",
        "",
        f"Machine: {platform.machine()}, {platform.system()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}, torch {torch.__version__}, gymnasium {gymnasium.__version__}, "
        f"mujoco {mujoco.__version__}; 1-min load average {load_start:.2f} at the start, {load_end:.2f} at "
        f"the end.{note} Cells are rates per CPU second of this process (all its threads) / per wall "
        "second; with other work on the machine, wall rates follow its load: compare ratios.",
        "",
        f"Produced by `python benchmarks/mujoco_backends.py --envs {' '.join(args.envs)} --num-envs "
        f"{' '.join(map(str, args.num_envs))} --batches {args.batches} --repeats {args.repeats} "
        f"--physics-steps {args.physics_steps}`; medians of {args.repeats} runs, each visiting every "
        "measurement in turn; one torch thread.",
        "",
    ]
    lines += _table(
        "Collected frames per second: `make_env(name, num_envs=N, seed=0, ...)` (with `DesignConditioning`, "
        f"default design), `Collector` with `RandomPolicy`, `frames_per_batch = 50 N`, {args.batches} timed "
        "batches after a warm-up batch.",
        coll,
        labels,
    )
    lines += _table(
        f"Bare `env.step` of the base env, env steps per second ({args.physics_steps} steps, no collector, no "
        "resets: `terminate_when_unhealthy=False`).",
        bare,
        labels,
        extra=("batched / physics loop (CPU)", lambda name, n, r: f"{r['batched'][1] / phys[(name, n)][LOOP][1]:.2f}"),
    )
    lines += [
        f"Physics alone, env steps per second ({args.physics_steps} env steps of N sub-envs, random "
        "controls, no observations).",
        "",
        "| env | N | " + " | ".join(f"{k} CPU / wall" for k in kinds) + " |",
        "|---|---|" + "---|" * len(kinds),
    ]
    for (name, n), row in phys.items():
        lines.append(f"| {name} | {n} | " + " | ".join(f"{row[k][1]:,.0f} / {row[k][0]:,.0f}" for k in kinds) + " |")
    lines += ["", *NOTES]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
