"""Env-step throughput of ecode against the physics limit and against Stable-Baselines3.

Usage:
    python benchmarks/throughput.py [--envs cartpole hopper walker2d ant humanoid]
                                    [--backend batched] [--nthread 2] [--steps 20000]
                                    [--ppo-steps 135168] [--repeats 3] [--out benchmarks/results/throughput]

For each env, in one run on this machine, it measures (env steps per second):

* ``physics_1core`` / ``physics_2cores``: raw MuJoCo ``mj_step`` (``nstep=frame_skip``) on the
  default model, one process / two processes (MuJoCo envs only);
* ``gymnasium``: ``gymnasium.make(<id>).step`` with random actions (one env);
* ``collect``: ecode's ``FastCollector`` (what training uses) over ``make_env`` with the UPN actor
  (``ppo.num_envs`` envs); ``torchrl_collect``: TorchRL's ``Collector`` on the same env and actor;
* ``ppo``: ecode's end-to-end PPO (``PPOTrainer.train``: collection and updates) with the env's
  ``conf/ppo/<env>.yaml`` settings (compiled: the trial's second run; the first holds the compile);
  ``ppo_overlap``: the same with ``ppo.overlap=true`` (collection in a second process, its physics on
  one thread, while the update runs here: see ``ecode/upn/overlap.py``); ``ppo_overlap_2threads``: the
  same with the collector's physics on two threads (batched MuJoCo backend only);
  ``ppo_refresh_2threads``: that with ``ppo.overlap_refresh=true`` (the collector takes the running update's
  weights after each epoch); ``ppo_defaults``: the env's defaults, what ``python -m ecode.train env=<env>``
  runs (``conf/ppo/<env>.yaml`` and ``conf/env/<env>.yaml``'s ``nthread``), the measurement above that has
  the same settings, measured on its own if none has;
  ``update_ms``: its update's ms per minibatch step; ``plain_update_ms``: the same step in plain
  PyTorch (no TorchRL, no TensorDict), a floor; ``update_ceiling``: the env steps/s that the
  update's cost alone allows;
* ``sb3_ppo``: Stable-Baselines3 PPO (MlpPolicy, 1 env, its defaults), if installed
  (``pip install -e ".[bench]"``); skipped otherwise.

Writes ``<out>.json`` and ``<out>.md`` with the ratios ecode/SB3 and ecode/physics and, for the env's
defaults, ecode's throughput targets (TARGETS) and whether this run met them.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import multiprocessing as mp
import os
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from omegaconf import OmegaConf
from torchrl.collectors import Collector

from ecode.envs import get_design_space, make_env
from ecode.upn import PPOConfig, PPOTrainer, make_upn
from ecode.upn.collector import FastCollector

ROOT = Path(__file__).resolve().parents[1]
GYM_IDS = {
    "cartpole": "CartPole-v1",
    "acrobot": "Acrobot-v1",
    "hopper": "Hopper-v5",
    "walker2d": "Walker2d-v5",
    "ant": "Ant-v5",
    "humanoid": "Humanoid-v5",
}


CLASSIC_CONTROL = ("cartpole", "acrobot")  # torch-native envs: no MuJoCo backend, the classic-control PPO set


def make_env_kwargs(env: str, backend: str = "batched", nthread: int = 1) -> dict:
    """``make_env`` keyword arguments: the MuJoCo backend (with its physics threads if batched), none for
    classic control."""
    if env in CLASSIC_CONTROL:
        return {}
    return {"backend": backend, "nthread": nthread} if backend == "batched" else {"backend": backend}


# ecode's end-to-end PPO targets on a 2-core machine: env steps/s, and for Hopper also the multiple of SB3's
# rate and the share of the 2-core physics limit.
TARGETS = {
    "cartpole": {"steps_per_s": 70_000},
    "hopper": {"steps_per_s": 10_000, "vs_sb3": 11, "vs_physics": 0.35},
    "walker2d": {"steps_per_s": 7_000},
    "ant": {"steps_per_s": 3_000},
    "humanoid": {"steps_per_s": 3_000},
}


def ppo_config(env: str, sequential: bool = True) -> PPOConfig:
    """The env's PPO settings, as `python -m ecode.train env=<env>` composes them; with ``sequential``
    (``ppo.overlap`` and ``ppo.overlap_refresh`` off, as the defaults of Hopper, Walker2d and Humanoid turn them
    on) the base that the benchmarks measuring overlap turn it on from."""
    conf = ROOT / "ecode" / "conf" / "ppo"
    merged = OmegaConf.create()
    for name in ("default", "mujoco" if env not in CLASSIC_CONTROL else None, env):
        if name:
            part = OmegaConf.load(conf / f"{name}.yaml")
            part.pop("defaults", None)
            merged = OmegaConf.merge(merged, part)
    config = OmegaConf.to_container(merged)
    return PPOConfig(**({**config, "overlap": False, "overlap_refresh": False} if sequential else config))


def default_settings(env: str, backend: str = "batched") -> tuple[PPOConfig, dict]:
    """The PPO settings and ``make_env`` keyword arguments that `python -m ecode.train env=<env>` runs with on
    ``backend``: ``conf/ppo/<env>.yaml`` and, for the batched backend, ``conf/env/<env>.yaml``'s ``nthread``."""
    nthread = 1 if env in CLASSIC_CONTROL else OmegaConf.load(ROOT / "ecode" / "conf" / "env" / f"{env}.yaml").nthread
    return ppo_config(env, sequential=False), make_env_kwargs(env, backend, nthread)


def targets_met(env: str, rate: float, vs_sb3: float | None, vs_physics: float | None) -> bool | None:
    """Whether a rate meets ecode's throughput targets for ``env`` (None: no target, or SB3 not measured)."""
    target = TARGETS.get(env)
    if target is None or ("vs_sb3" in target and vs_sb3 is None):
        return None
    return (
        rate >= target["steps_per_s"]
        and (vs_sb3 or 0) >= target.get("vs_sb3", 0)
        and (vs_physics or 0) >= target.get("vs_physics", 0)
    )


def target_text(env: str) -> str:
    target = TARGETS.get(env)
    if target is None:
        return "–"
    parts = [f"{target['steps_per_s'] / 1000:g}k"]
    if "vs_sb3" in target:
        parts.append(f"{target['vs_sb3']}× SB3")
    if "vs_physics" in target:
        parts.append(f"{target['vs_physics']:.0%} of physics")
    return ", ".join(parts)


def _physics_worker(gym_id: str, steps: int, queue) -> None:
    torch.set_num_threads(1)
    import mujoco

    env = gym.make(gym_id).unwrapped
    model, data = env.model, env.data
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.4, 0.4, size=(1000, model.nu))
    start = time.perf_counter()
    for i in range(steps):
        data.ctrl[:] = actions[i % 1000]
        mujoco.mj_step(model, data, nstep=env.frame_skip)
        if i % 1000 == 999:
            mujoco.mj_resetData(model, data)
    queue.put(steps / (time.perf_counter() - start))


def physics_rate(gym_id: str, steps: int, processes: int) -> float:
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    workers = [ctx.Process(target=_physics_worker, args=(gym_id, steps, queue)) for _ in range(processes)]
    for w in workers:
        w.start()
    rates = [queue.get() for _ in workers]
    for w in workers:
        w.join()
    return float(sum(rates))


def gymnasium_rate(gym_id: str, steps: int) -> float:
    env = gym.make(gym_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def collect_rate(env_name: str, cfg: PPOConfig, steps: int, env_kwargs: dict, fast: bool) -> float:
    env = make_env(env_name, num_envs=cfg.num_envs, seed=0, **env_kwargs)
    actor, _ = make_upn(env.observation_spec, env.full_action_spec["action"], **cfg.network_kwargs())
    rollout = max(64, cfg.frames_per_batch // cfg.num_envs)
    batches = 1 + -(-steps // (rollout * cfg.num_envs))
    if fast:
        collector = FastCollector(env, actor, rollout_length=rollout, iterations=batches)
    else:
        collector = Collector(
            env,
            actor,
            frames_per_batch=rollout * cfg.num_envs,
            total_frames=-1,
            auto_register_policy_transforms=False,
            trust_policy=True,
            track_traj_ids=False,
        )
    it = iter(collector)
    next(it)  # warm-up
    start, done = time.perf_counter(), 0
    while done < steps:
        done += next(it).numel()
    rate = done / (time.perf_counter() - start)
    if not fast:
        collector.shutdown()
    env.close()
    return rate


def ppo_rate(env_name: str, cfg: PPOConfig, steps: int, env_kwargs: dict) -> dict:
    """ecode's end-to-end PPO on one trial of ``steps``: env steps/s, share of time in updates, sub-envs and
    update ms per minibatch step. With ``ppo.compile``, the trial is measured the second time it runs: the
    first, of the same shapes, holds the one-off compile (and any recompile for a shape)."""
    trainer = PPOTrainer(functools.partial(make_env, env_name, **env_kwargs), cfg, seed=0)
    design = get_design_space(env_name).default
    if cfg.compile is not False or cfg.overlap:  # "auto" compiles the shared UPN; overlap starts a process
        trainer.train(design, steps)
    result = trainer.train(design, steps)
    trainer.close()
    return {
        "ppo": result.steps / result.wall_time_s,
        "ppo_update_share": result.update_time_s / result.wall_time_s,
        "ppo_num_envs": result.num_envs,
        "update_ms": 1e3 * result.update_time_s / minibatch_steps(trainer.config, result),
    }


def minibatch_steps(cfg: PPOConfig, result) -> int:
    """How many PPO minibatch steps a trial's updates took (``result``: its ``TrialResult``)."""
    batch = result.num_envs * (result.steps // (result.iterations * result.num_envs))
    return result.iterations * cfg.epochs * -(-batch // min(cfg.minibatch_size, batch))


def plain_update_ms(env_name: str, cfg: PPOConfig, steps: int = 300) -> float:
    """ms per PPO minibatch step written in plain PyTorch, no TorchRL or TensorDict: the same actor and critic
    MLPs on [observation, design], the clipped loss with a Gaussian (continuous) or categorical log-prob, backward,
    gradient clip and fused Adam on ``cfg.minibatch_size`` samples. A floor for ecode's TorchRL update:
    what this machine's PyTorch needs for the same work."""
    env = make_env(env_name, num_envs=1)
    n_in = sum(env.observation_spec[k].shape[-1] for k in ("observation", "design"))
    discrete = not env.action_spec.dtype.is_floating_point
    n_act = env.action_spec.space.n if discrete else env.action_spec.shape[-1]
    env.close()

    def mlp(out: int) -> torch.nn.Sequential:
        layers, width = [], n_in
        for hidden in cfg.hidden_sizes:
            layers += [torch.nn.Linear(width, hidden), torch.nn.Tanh()]
            width = hidden
        return torch.nn.Sequential(*layers, torch.nn.Linear(width, out))

    actor, critic = mlp(n_act if discrete else 2 * n_act), mlp(1)
    params = [*actor.parameters(), *critic.parameters()]
    optimizer = torch.optim.Adam(params, lr=cfg.lr, fused=True)
    b = cfg.minibatch_size
    x, adv, old_log_prob, target = torch.randn(b, n_in), torch.randn(b), torch.randn(b), torch.randn(b, 1)
    action = torch.randint(n_act, (b,)) if discrete else torch.rand(b, n_act) * 1.8 - 0.9

    def step() -> None:
        out = actor(x)
        if discrete:
            log_prob = out.log_softmax(-1).gather(-1, action[:, None])[:, 0]
        else:
            loc, scale = out.chunk(2, -1)
            dist = torch.distributions.Normal(loc, torch.nn.functional.softplus(scale) + 1e-4)
            log_prob = dist.log_prob(torch.atanh(action)).sum(-1) - torch.log1p(-action.pow(2)).sum(-1)
        ratio = (log_prob - old_log_prob).exp()
        a = (adv - adv.mean()) / (adv.std() + 1e-8)
        loss = -torch.min(ratio * a, ratio.clamp(1 - cfg.clip_epsilon, 1 + cfg.clip_epsilon) * a).mean()
        loss = loss + cfg.critic_coeff * (critic(x) - target).pow(2).mean()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm, foreach=True)
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    for _ in range(30):
        step()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    return 1e3 * (time.perf_counter() - start) / steps


def update_ceiling(cfg: PPOConfig, update_ms: float) -> float:
    """The env steps/s PPO could reach if collection were free: a ``frames_per_batch`` batch costs
    ``epochs * ceil(frames_per_batch / minibatch_size)`` minibatch steps of ``update_ms``."""
    steps = cfg.epochs * -(-cfg.frames_per_batch // cfg.minibatch_size)
    return cfg.frames_per_batch / (steps * update_ms / 1e3)


def sb3_rate(gym_id: str, steps: int) -> float | None:
    try:
        from stable_baselines3 import PPO
    except ImportError:
        return None
    model = PPO("MlpPolicy", gym.make(gym_id), seed=0, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    # the steps it ran: SB3 collects whole rollouts of n_steps (2048), so 20,000 asked are 20,480 run
    return model.num_timesteps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["cartpole", "hopper", "walker2d", "ant", "humanoid"])
    parser.add_argument("--backend", default="batched", help="MuJoCo env backend (make_env's backend=)")
    parser.add_argument("--nthread", type=int, default=2, help="physics threads of the batched backend")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument(
        "--ppo-steps",
        type=int,
        default=135_168,
        help="steps of the end-to-end PPO trial (default: ECoDe's largest trial at 2.13M, 27 units)",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="the short measurements (all but the PPO trial and SB3) report the best of this many",
    )
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "throughput"))
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats} is invalid: at least 1")

    def best(measure, *a, **kw) -> float:  # this VM's speed drifts by up to 2x within minutes: best of n
        return max(measure(*a, **kw) for _ in range(args.repeats))

    torch.set_num_threads(1)

    rows = []
    for env in args.envs:
        gym_id = GYM_IDS[env]
        mujoco_env = env not in CLASSIC_CONTROL
        env_kwargs = make_env_kwargs(env, args.backend, args.nthread)
        cfg = ppo_config(env)
        row = {
            "env": env,
            "num_envs": cfg.num_envs,
            "backend": (f"{args.backend}, nthread {args.nthread}" if args.backend == "batched" else args.backend)
            if mujoco_env
            else "torch (native)",
        }
        if mujoco_env:
            row["physics_1core"] = best(physics_rate, gym_id, args.steps, 1)
            row["physics_2cores"] = best(physics_rate, gym_id, args.steps, 2)
        row["gymnasium"] = best(gymnasium_rate, gym_id, args.steps)
        collect_steps = args.steps * (10 if not mujoco_env else 1)
        row["collect"] = best(collect_rate, env, cfg, collect_steps, env_kwargs, fast=True)
        row["torchrl_collect"] = best(collect_rate, env, cfg, collect_steps, env_kwargs, fast=False)
        ppo_steps = args.ppo_steps * (3 if not mujoco_env else 1)
        row.update(ppo_rate(env, cfg, ppo_steps, env_kwargs))
        overlap_kwargs = {**env_kwargs, "nthread": 1} if "nthread" in env_kwargs else env_kwargs
        overlapped = ppo_rate(env, dataclasses.replace(cfg, overlap=True), ppo_steps, overlap_kwargs)
        row["ppo_overlap"], row["ppo_overlap_update_share"] = overlapped["ppo"], overlapped["ppo_update_share"]
        # (overlap, overlap_refresh, nthread) of each measurement, to find the env's defaults among them
        measured = {
            (False, False, env_kwargs.get("nthread")): "ppo",
            (True, False, overlap_kwargs.get("nthread")): "ppo_overlap",
        }
        if mujoco_env and args.backend == "batched":  # the collector's physics on both cores, beside the update
            kwargs_2threads = {**env_kwargs, "nthread": 2}
            row["ppo_overlap_2threads"] = ppo_rate(
                env, dataclasses.replace(cfg, overlap=True), ppo_steps, kwargs_2threads
            )["ppo"]
            row["ppo_refresh_2threads"] = ppo_rate(
                env, dataclasses.replace(cfg, overlap=True, overlap_refresh=True), ppo_steps, kwargs_2threads
            )["ppo"]
            measured.update({(True, False, 2): "ppo_overlap_2threads", (True, True, 2): "ppo_refresh_2threads"})
        defaults, default_kwargs = default_settings(env, args.backend)
        nthread = default_kwargs.get("nthread")
        key = (defaults.overlap, defaults.overlap and defaults.overlap_refresh, nthread)
        row["defaults"] = f"overlap {defaults.overlap}, refresh {defaults.overlap_refresh}" + (
            f", nthread {nthread}" if nthread else ""
        )
        if key in measured:
            row["ppo_defaults"] = row[measured[key]]
        else:
            row["ppo_defaults"] = ppo_rate(
                env,
                dataclasses.replace(cfg, overlap=defaults.overlap, overlap_refresh=defaults.overlap_refresh),
                ppo_steps,
                default_kwargs,
            )["ppo"]
        row["plain_update_ms"] = min(plain_update_ms(env, cfg) for _ in range(args.repeats))
        row["update_ceiling"] = update_ceiling(cfg, row["update_ms"])
        row["compile"] = cfg.compile
        row["sb3_ppo"] = sb3_rate(gym_id, args.steps)
        row["ppo_vs_sb3"] = row["ppo"] / row["sb3_ppo"] if row["sb3_ppo"] else None
        row["ppo_vs_physics_2cores"] = row["ppo"] / row["physics_2cores"] if mujoco_env else None
        row["overlap_vs_sb3"] = row["ppo_overlap"] / row["sb3_ppo"] if row["sb3_ppo"] else None
        row["overlap_vs_physics_2cores"] = row["ppo_overlap"] / row["physics_2cores"] if mujoco_env else None
        row["defaults_vs_sb3"] = row["ppo_defaults"] / row["sb3_ppo"] if row["sb3_ppo"] else None
        row["defaults_vs_physics_2cores"] = row["ppo_defaults"] / row["physics_2cores"] if mujoco_env else None
        row["target_met"] = targets_met(
            env, row["ppo_defaults"], row["defaults_vs_sb3"], row["defaults_vs_physics_2cores"]
        )
        rows.append(row)
        print(json.dumps(row), flush=True)

    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, Python {platform.python_version()}, "
        f"torch {torch.__version__}, one torch thread; load average at the end {os.getloadavg()[0]:.2f}"
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/throughput.py " + " ".join(
        f"--{k} {' '.join(map(str, v)) if isinstance(v, list) else v}"
        for k, v in vars(args).items()
        if v is not None and k != "out"
    ).replace("--ppo_steps", "--ppo-steps")
    out.with_suffix(".json").write_text(
        json.dumps({"machine": machine, "command": command, "rows": rows}, indent=2) + "\n"
    )

    def fmt(x, missing="–"):
        return missing if x is None else (f"{x:,.0f}" if x >= 10 else f"{x:.2f}")

    lines = [
        "# Throughput (env steps per second)",
        "",
        f"Machine: {machine}.",
        "",
        f"Produced by `{command}`.",
        "",
        "| env | backend | physics 1 core | physics 2 cores | gymnasium step | ecode collect | TorchRL Collector | "
        "ecode PPO (sub-envs, time in updates) | ecode PPO, `ppo.overlap=true` (time in updates) | "
        "overlap, collector on 2 physics threads | overlap and refresh, 2 physics threads | SB3 PPO | "
        "ecode PPO / SB3 (overlap) | ecode PPO / physics 2 cores (overlap) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['backend']} | {fmt(r.get('physics_1core'))} | {fmt(r.get('physics_2cores'))} | "
            f"{fmt(r['gymnasium'])} | {fmt(r['collect'])} | {fmt(r['torchrl_collect'])} | "
            f"{fmt(r['ppo'])} ({r['ppo_num_envs']}, {r['ppo_update_share']:.0%}) | "
            f"{fmt(r['ppo_overlap'])} ({r['ppo_overlap_update_share']:.0%}) | {fmt(r.get('ppo_overlap_2threads'))} | "
            f"{fmt(r.get('ppo_refresh_2threads'))} | "
            f"{fmt(r['sb3_ppo'], 'not installed')} | {fmt(r['ppo_vs_sb3'])} ({fmt(r['overlap_vs_sb3'])}) | "
            f"{fmt(r['ppo_vs_physics_2cores'])} ({fmt(r['overlap_vs_physics_2cores'])}) |"
        )
    lines += [
        "",
        "With `ppo.overlap=true` the next batch is collected in a second process (physics on one thread) "
        "while this one updates, so a batch costs about the larger of collection and update, not their sum; "
        "its time in updates is the share of the trial's wall time that the update ran. The column after it "
        "gives the collector's physics two threads (`env.nthread=2`), which then share the cores with the "
        "update; the refresh column also has the collector take the running update's weights after each "
        "epoch (`ppo.overlap_refresh=true`).",
    ]
    lines += [
        "",
        "The env's defaults (what `python -m ecode.train env=<env>` runs: `conf/ppo/<env>.yaml`, "
        "`conf/env/<env>.yaml`'s `nthread`) against ecode's end-to-end targets:",
        "",
        "| env | defaults | ecode PPO, defaults | / SB3 PPO | / physics 2 cores | target | met |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        met = {True: "yes", False: "**no**", None: "–"}[r["target_met"]]
        lines.append(
            f"| {r['env']} | {r['defaults']} | {fmt(r['ppo_defaults'])} | {fmt(r['defaults_vs_sb3'])} | "
            f"{fmt(r['defaults_vs_physics_2cores'])} | {target_text(r['env'])} | {met} |"
        )
    lines += [
        "",
        "Where the time goes: the PPO update's cost per minibatch step, ecode's (TorchRL's `ClipPPOLoss` "
        "and modules, `ppo.compile` as configured) against the same step in plain PyTorch, and the env steps/s "
        "that update cost alone allows (collection free).",
        "",
        "| env | ppo.compile | minibatch, epochs, frames per batch | ecode update ms / minibatch | "
        "plain PyTorch ms / minibatch | update-bound ceiling (steps/s) | ecode collect + update predicted |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cfg = ppo_config(r["env"])
        predicted = 1 / (1 / r["collect"] + 1 / r["update_ceiling"])
        lines.append(
            f"| {r['env']} | {r['compile']} | {cfg.minibatch_size}, {cfg.epochs}, {cfg.frames_per_batch} | "
            f"{r['update_ms']:.2f} | {r['plain_update_ms']:.2f} | {fmt(r['update_ceiling'])} | "
            f"{fmt(predicted)} |"
        )
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
