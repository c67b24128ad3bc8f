"""The run loop: the one place where scheduler, trainer and envs meet.

``run(cfg, run_dir)`` asks the scheduler for trials, trains each with the PPO
trainer, tells the scheduler the score and journals every trial, then evaluates
the best design and writes the run's results:

* ``trials.jsonl`` — one line per trial (bracket, rung, design, steps, score, wall time);
* ``summary.json`` — the run's outcome (best design, final return, budget used);
* ``best_design.json`` — the best design, name -> value in its own units;
* ``best_design.xml`` — for MuJoCo robots, the best design's compiled model (MJCF);
* ``policy.pt`` — the final policy bank (trainer state);
* ``best_policy.pt`` — the policy weights as they were when the best trial ended;
* ``checkpoint.pt`` — the search state after the last completed trial (resume from it);
* ``logs/`` — per-trial metrics through a TorchRL logger (CSV by default).
"""
from __future__ import annotations

import contextlib
import functools
import importlib.util
import json
import logging
import math
import os
import random
import signal
import statistics
import threading
import time
from pathlib import Path

import numpy as np
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers import get_logger
from tqdm import tqdm

from ecode.checkpoint import (
    CHECKPOINT_VERSION,
    CheckpointError,
    config_diff,
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from ecode.envs import DesignFailure, export_design_xml, get_design_space, make_env
from ecode.envs.mujoco import register_robot, robot_names
from ecode.schedulers import steps_per_unit
from ecode.upn import PPOConfig, PPOTrainer

log = logging.getLogger("ecode")
CHECKPOINT = "checkpoint.pt"
#: which policy the final evaluation of the best design uses
FINAL_POLICIES = ("best", "last")


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def build(cfg: DictConfig):
    """Instantiate ``(space, scheduler, trainer, steps_per_unit)`` from a run config."""
    if OmegaConf.is_missing(cfg.env, "robot"):
        raise ValueError("env=robot needs env.robot=<path of a robot YAML> (see ecode/envs/mujoco/robots/hopper.yaml)")
    if cfg.env.get("robot"):  # env=robot: a robot YAML of the user's, registered under env.name
        register_robot(cfg.env.robot, name=cfg.env.name, overwrite=True)
    space = get_design_space(cfg.env.name)
    env_kwargs = OmegaConf.to_container(cfg.env.kwargs, resolve=True)
    if cfg.env.get("backend") is not None:  # MuJoCo envs: env.backend=batched|gymnasium
        env_kwargs["backend"] = cfg.env.backend
        if cfg.env.backend == "batched":
            env_kwargs["nthread"] = int(cfg.env.get("nthread", 1))
    env_fn = functools.partial(make_env, cfg.env.name, **env_kwargs)
    try:
        scheduler = instantiate(cfg.scheduler.search, space=space, seed=cfg.seed)
    except InstantiationException as error:  # Hydra wraps the scheduler's own ValueError
        cause = error.__cause__ if error.__cause__ is not None else error
        raise ValueError(f"scheduler.search: {cause}") from error
    trainer = PPOTrainer(
        env_fn,
        PPOConfig(**OmegaConf.to_container(cfg.ppo, resolve=True)),
        policy_mode=cfg.scheduler.policy_mode,
        seed=cfg.seed,
    )
    if getattr(scheduler, "needs_value_fn", False):  # Coadaptation: designs chosen by the shared critic
        if trainer.policy_mode != "shared":
            raise ValueError(f"scheduler={cfg.scheduler.name} chooses designs with the shared critic: "
                             f"it needs scheduler.policy_mode=shared, not {cfg.scheduler.policy_mode}")
        scheduler.value_fn = trainer.design_values
    spu = steps_per_unit(
        int(cfg.budget.total_steps), scheduler.total_resource, scheduler.min_resource, trainer.min_trial_steps
    )
    return space, scheduler, trainer, spu


#: TorchRL loggers and the package each needs (installed with ``pip install -e ".[<name>]"``)
LOGGER_PACKAGES = {"csv": None, "tensorboard": "tensorboard", "wandb": "wandb", "mlflow": "mlflow"}


def make_logger(name: str | None, run_dir: Path):
    """TorchRL's logger ``name`` writing under ``run_dir/logs`` (None for ``""``).

    W&B runs offline unless ``WANDB_MODE`` says otherwise (``wandb sync`` uploads later).
    """
    if not name:
        return None
    if name not in LOGGER_PACKAGES:
        raise ValueError(f"logger={name} is unknown: choose from {', '.join(LOGGER_PACKAGES)} or '' (none)")
    package = LOGGER_PACKAGES[name]
    if package is not None and importlib.util.find_spec(package) is None:
        raise ValueError(f"logger={name} needs the {package} package: pip install -e '.[{name}]'")
    kwargs = {}
    if name == "wandb":
        os.environ.setdefault("WANDB_MODE", "offline")
        kwargs["wandb_kwargs"] = {"dir": str(run_dir), "project": "ecode"}
    return get_logger(name, logger_name=str(run_dir / "logs"), experiment_name="ecode", **kwargs)


def next_trials(scheduler, together: bool) -> list:
    """The next trials to train: the rest of the current rung, or just the next one."""
    if together:
        return scheduler.ask_rung()
    trial = scheduler.ask()
    return [] if trial is None else [trial]


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


#: config keys that do not change a run's results (a resumed run may differ in them)
VOLATILE_KEYS = ("progress", "logger", "resume", "render")
#: recorded config keys that change a run's speed, never its numbers: a resumed run may differ in them
SPEED_KEYS = ("env.nthread",)


def run_config(cfg: DictConfig) -> dict:
    """The resolved config a checkpoint records, without :data:`VOLATILE_KEYS`."""
    container = OmegaConf.to_container(cfg, resolve=True)
    return {k: v for k, v in container.items() if k not in VOLATILE_KEYS and k != "hydra"}


def run(cfg: DictConfig, run_dir: str | Path) -> dict:
    """Run one co-design search and write its results to ``run_dir``; returns the summary.

    After every completed trial (every rung, when a rung's trials train
    together) the whole search state is checkpointed to
    ``run_dir/checkpoint.pt``. If that file exists the run continues from it
    (same config required) and ends as if it had never stopped; a trial cut off
    by the stop is rerun from its start and its partial steps are not counted.
    """
    start = time.perf_counter()
    if cfg.final_policy not in FINAL_POLICIES:
        raise ValueError(f"final_policy={cfg.final_policy!r} is invalid: choose from {', '.join(FINAL_POLICIES)}")
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(int(cfg.torch_threads))
    seed_everything(int(cfg.seed))
    space, scheduler, trainer, spu = build(cfg)
    config = run_config(cfg)
    ckpt_path = run_dir / CHECKPOINT
    ledger = {"env_steps": 0, "n_trials": 0, "n_failed": 0, "wall_time_s": 0.0, "ppo_iterations": 0}
    journal: list[dict] = []
    best_weights = None  # the policy as it was when the best trial so far ended
    if ckpt_path.exists():
        saved = load_checkpoint(ckpt_path)
        diff, added, speed = config_diff(saved["config"], config, speed_keys=SPEED_KEYS)
        if speed:
            log.info("resuming %s with other speed settings (%s)", run_dir, "; ".join(speed))
        if added:  # a run started by an earlier ecode: its settings since added take their current values
            log.warning("%s was started before these settings existed; resuming with %s", run_dir, ", ".join(added))
        if diff:
            raise CheckpointError(
                f"{run_dir} holds a run of a different config ({'; '.join(diff)}): refusing to resume it; "
                "use the same overrides, or another hydra.run.dir for a new run"
            )
        scheduler.load_state_dict(saved["scheduler"])
        trainer.load_state_dict(saved["trainer"])
        set_rng_state(saved["rng"])
        ledger, journal, best_weights = saved["ledger"], saved["journal"], saved["best_weights"]
        log.info("resuming %s after %d trials (%d env steps)", run_dir, ledger["n_trials"], ledger["env_steps"])
    _write_journal(run_dir / "trials.jsonl", journal)
    logger = make_logger(cfg.logger, run_dir)

    def count_iteration(metrics: dict[str, float]) -> None:  # the run's PPO iteration counter: each trial's span
        if logger is not None:
            for name, value in metrics.items():
                logger.log_scalar(f"ppo/{name}", value, step=ledger["ppo_iterations"])
        ledger["ppo_iterations"] += 1

    trainer.on_iteration = count_iteration

    # The shared UPN can train all trials of a rung at once (one batched env, a
    # design per group of sub-envs); per-design policies go one trial at a time.
    together = bool(cfg.concurrent_trials) and trainer.policy_mode == "shared"
    budget = int(cfg.budget.total_steps)
    with _sigint_noted() as interrupted, open(run_dir / "trials.jsonl", "a") as journal_file, tqdm(
        total=budget, initial=ledger["env_steps"], unit="step", unit_scale=True, disable=not cfg.progress,
        desc=f"{cfg.env.name}/{cfg.scheduler.name}",
    ) as bar:
        while trials := next_trials(scheduler, together):
            tick, first_iteration = time.perf_counter(), ledger["ppo_iterations"]
            results = trainer.train_many([t.design for t in trials], trials[0].resource * spu,
                                         [t.config_id for t in trials])
            records = []
            for trial, result in zip(trials, results):
                scheduler.tell(trial, result.score)
                ledger["env_steps"] += result.steps
                records.append({
                    **trial.to_dict(),
                    "design": space.as_dict(trial.design),
                    "steps": result.steps,
                    "score": _finite(result.score),
                    "episodes": result.episodes,
                    "num_envs": result.num_envs,
                    "wall_time_s": round(result.wall_time_s, 4),
                    "update_time_s": round(result.update_time_s, 4),
                    "ppo_iterations": [first_iteration, ledger["ppo_iterations"]],
                    "skipped_steps": result.skipped_steps,
                    "failed": result.failed,
                    "error": result.error,
                })
                if result.skipped_steps:
                    log.warning("trial %d skipped %d PPO minibatch steps whose gradient was not finite",
                                trial.trial_id, result.skipped_steps)
                if result.failed:
                    ledger["n_failed"] += 1
                    log.warning("trial %d failed and is scored -inf: %s", trial.trial_id, result.error)
                if logger is not None:
                    for name, value in (("score", result.score), ("steps", result.steps),
                                        ("env_steps", ledger["env_steps"]), ("wall_time_s", result.wall_time_s),
                                        *result.losses.items()):
                        logger.log_scalar(f"trial/{name}", value, step=ledger["n_trials"])
                ledger["n_trials"] += 1
            ledger["wall_time_s"] += time.perf_counter() - tick
            journal.extend(records)
            best_trial, _ = scheduler.best()
            if any(t.trial_id == best_trial.trial_id for t in trials):
                best_weights = trainer.weights(best_trial.design, best_trial.config_id)
            save_checkpoint(ckpt_path, {
                "version": CHECKPOINT_VERSION,
                "config": config,
                "scheduler": scheduler.state_dict(),
                "trainer": trainer.state_dict(),
                "rng": rng_state(),
                "ledger": ledger,
                "journal": journal,
                "best_weights": best_weights,
            })
            for record in records:
                journal_file.write(json.dumps(record) + "\n")
            journal_file.flush()
            bar.update(sum(r["steps"] for r in records))
            bar.set_postfix(trials=ledger["n_trials"], bracket=trials[-1].bracket, rung=trials[-1].rung,
                            best=f"{scheduler.best()[1]:.1f}")
            if interrupted:  # a Ctrl-C that library code swallowed: stop now, after the checkpoint
                raise KeyboardInterrupt
    trainer.close()  # ppo.overlap's collector process (the final evaluation runs here)

    best_trial, best_score = scheduler.best()
    best_design = space.as_dict(best_trial.design)
    final_error = None
    try:
        weights = best_weights if cfg.final_policy == "best" else None
        final = trainer.evaluate(best_trial.design, int(cfg.final_eval_episodes), key=best_trial.config_id,
                                 weights=weights)
    except DesignFailure as failure:  # every design failed: the search ran, its best cannot be shown
        final, final_error = [], str(failure)
        log.warning("the final evaluation of the best design failed: %s", failure)
    if cfg.env.name in robot_names():
        export_design_xml(cfg.env.name, best_trial.design, run_dir / "best_design.xml")
    summary = {
        "env": cfg.env.name,
        "scheduler": cfg.scheduler.name,
        "policy_mode": cfg.scheduler.policy_mode,
        "final_policy": cfg.final_policy,
        "seed": int(cfg.seed),
        "best_design": best_design,
        "best_score": _finite(best_score),
        "best_trial": best_trial.trial_id,
        "final_return_mean": statistics.fmean(final) if final else None,
        "final_return_std": statistics.pstdev(final) if final else None,
        "final_returns": final,
        "final_error": final_error,
        "n_failed_trials": ledger["n_failed"],
        "env_steps": ledger["env_steps"],
        "budget_steps": budget,
        "steps_per_unit": spu,
        "n_trials": ledger["n_trials"],
        "search_wall_time_s": round(ledger["wall_time_s"], 3),
        "wall_time_s": round(time.perf_counter() - start, 3),
    }
    (run_dir / "best_design.json").write_text(json.dumps(best_design, indent=2) + "\n")
    torch.save(trainer.state_dict(), run_dir / "policy.pt")
    if best_weights is not None:
        torch.save(best_weights, run_dir / "best_policy.pt")
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if cfg.get("render"):
        try:
            from ecode.render import render_run

            gif, png = render_run(run_dir)
            log.info("rendered the best design: %s, %s", gif, png)
        except Exception as error:  # noqa: BLE001 - a finished search must not fail for want of OpenGL
            log.warning("could not render the best design (%s): see python -m ecode.render --help", error)
    return summary


@contextlib.contextmanager
def _sigint_noted():
    """Notes every SIGINT (and raises KeyboardInterrupt as Python does) while the search runs.

    KeyboardInterrupt raised where library code swallows it (a finaliser, a
    broad ``except``) would let the run go on; the note makes the loop stop at
    the next checkpoint anyway.
    """
    noted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return

    def handler(signum, frame):
        noted.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)


def _write_journal(path: Path, records: list[dict]) -> None:
    """(Re)writes ``trials.jsonl`` with the checkpointed trials (dropping any of a cut-off rung)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in records))
    os.replace(tmp, path)
