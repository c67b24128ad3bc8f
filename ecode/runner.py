"""The run loop: the one place where scheduler, trainer and envs meet.

``run(cfg, run_dir)`` asks the scheduler for trials, trains each with the PPO
trainer, tells the scheduler the score and journals every trial, then evaluates
the best design and writes the run's results:

* ``trials.jsonl`` — one line per trial (bracket, rung, design, steps, score, wall time);
* ``summary.json`` — the run's outcome (best design, final return, budget used; the final returns under
  both ``best`` and ``latest`` as ``final_returns_by_policy``);
* ``best_design.json`` — the best design, name -> value in its own units;
* ``best_design.xml`` — for MuJoCo robots, the best design's compiled model (MJCF);
* ``policy.pt`` — the final policy bank (trainer state);
* ``best_policy.pt`` — the policy weights the final evaluation kept for the best design (see ``final_policy``);
* ``checkpoint.pt`` — the search state after the last completed trial, and the progress of the trials
  running then, at most ``checkpoint_interval_s`` old (resume from it);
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
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers import get_logger
from tqdm import tqdm

import ecode.config  # noqa: F401 - registers the schema that conf/config.yaml starts from
from ecode.checkpoint import (
    CHECKPOINT_VERSION,
    CheckpointError,
    config_diff,
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from ecode.envs import DesignFailure, env_names, export_design_xml, get_design_space, make_env
from ecode.envs.mujoco import register_robot, robot_names
from ecode.heap import frozen_between_groups, release_free_memory
from ecode.rundata import JOURNAL_FILE
from ecode.schedulers import steps_per_unit
from ecode.upn import PPOConfig, PPOTrainer

log = logging.getLogger("ecode")
CHECKPOINT = "checkpoint.pt"
LOCK_FILE = ".lock"
#: which policy the final evaluation of the best design uses (see ``RunConfig.final_policy``)
FINAL_POLICIES = ("best", "latest", "last")


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def build(cfg: DictConfig):
    """Instantiate ``(space, scheduler, trainer, steps_per_unit)`` from a run config."""
    if not cfg.env.get("robot") and cfg.env.name not in env_names():  # env=robot without its YAML
        raise ValueError("env=robot needs env.robot=<path of a robot YAML> (see ecode/envs/mujoco/robots/hopper.yaml)")
    if cfg.env.get("robot"):  # env=robot: a robot YAML of the user's, registered under env.name
        register_robot(cfg.env.robot, name=cfg.env.name, overwrite=True)
    space = get_design_space(cfg.env.name)
    env_kwargs = OmegaConf.to_container(cfg.env.kwargs, resolve=True)
    if cfg.env.get("backend") is not None:  # MuJoCo envs: env.backend=batched|gymnasium|warp
        env_kwargs["backend"] = cfg.env.backend
        if cfg.env.backend == "batched":
            env_kwargs["nthread"] = cfg.env.get("nthread", 1)  # an int, or "auto" (the env resolves it)
        if cfg.env.backend == "warp" and str(cfg.get("device", "cpu")).startswith("cpu"):
            warnings.warn(
                "env.backend=warp with device=cpu runs MuJoCo Warp on warp's CPU device, which is for correctness "
                "checks (it launches each kernel from Python, so every physics step is slow whatever the number of "
                "sub-envs): use device=cuda, or env.backend=batched on a CPU",
                UserWarning,
                stacklevel=2,
            )
    env_fn = functools.partial(make_env, cfg.env.name, **env_kwargs)
    try:
        scheduler = instantiate(cfg.scheduler.search, space=space, seed=cfg.seed)
    except InstantiationException as error:  # Hydra wraps the scheduler's own ValueError
        cause = error.__cause__ if error.__cause__ is not None else error
        raise ValueError(f"scheduler.search: {cause}") from error
    trainer = PPOTrainer(
        env_fn,
        PPOConfig.from_config(cfg.ppo),
        policy_mode=cfg.scheduler.policy_mode,
        seed=cfg.seed,
        device=cfg.get("device", "cpu"),
    )
    if getattr(scheduler, "needs_value_fn", False):  # Coadaptation: designs chosen by the shared critic
        if trainer.policy_mode != "shared":
            raise ValueError(
                f"scheduler={cfg.scheduler.name} chooses designs with the shared critic: "
                f"it needs scheduler.policy_mode=shared, not {cfg.scheduler.policy_mode}"
            )
        scheduler.value_fn = trainer.design_values
    spu = steps_per_unit(
        int(cfg.budget.total_steps),
        scheduler.total_resource,
        scheduler.min_resource,
        trainer.min_trial_steps,
        min_trial_reason=trainer.min_trial_reason,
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
VOLATILE_KEYS = ("progress", "logger", "resume", "render", "checkpoint_interval_s")
#: recorded config keys that change a run's speed, never its numbers: a resumed run may differ in them
SPEED_KEYS = ("env.nthread",)
#: recorded config keys that change only the final evaluation, never the search: a finished run resumed with
#: others is evaluated again under them
EVALUATION_KEYS = ("final_policy", "final_eval_episodes")


def run_config(cfg: DictConfig) -> dict:
    """The resolved config a checkpoint records, without :data:`VOLATILE_KEYS`."""
    container = OmegaConf.to_container(cfg, resolve=True)
    return {k: v for k, v in container.items() if k not in VOLATILE_KEYS and k != "hydra"}


@dataclass
class Ledger:
    """A run's counters, checkpointed with it: env steps, trials, failed trials, search time, PPO iterations."""

    env_steps: int = 0
    n_trials: int = 0
    n_failed: int = 0
    wall_time_s: float = 0.0
    ppo_iterations: int = 0


@dataclass
class SearchState:
    """What a search has done so far, beyond the scheduler's and trainer's own state: the ledger, the journal of
    finished trials, the policy as it was when the best trial so far ended (``best_weights``) and as it was when
    the best design's last trial so far ended (``latest_weights``)."""

    ledger: Ledger = field(default_factory=Ledger)
    journal: list[dict] = field(default_factory=list)
    best_weights: dict | None = None
    latest_weights: dict | None = None
    settings: str = ""  # the run's non-default overrides, as its directory names them
    #: where the checkpoint left the trial group it was taken in (PPO iterations and env steps done), if it was
    rung_progress: dict | None = None


def resume_search(ckpt_path: Path, config: dict, scheduler, trainer, settings: str = "") -> SearchState:
    """The state of the search checkpointed at ``ckpt_path`` (loaded into ``scheduler`` and ``trainer``, and the
    random generators), or a fresh one of ``settings`` when there is no checkpoint.

    Raises:
        CheckpointError: the checkpoint holds a run of another config.
    """
    if not ckpt_path.exists():
        return SearchState(settings=settings)
    run_dir = ckpt_path.parent
    saved = load_checkpoint(ckpt_path)
    diff, added, speed = config_diff(saved["config"], config, speed_keys=SPEED_KEYS + EVALUATION_KEYS)
    if speed:
        log.info("resuming %s with other speed or evaluation settings (%s)", run_dir, "; ".join(speed))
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
    ledger = Ledger(**saved["ledger"])
    state = SearchState(ledger, saved["journal"], saved["best_weights"], settings=saved.get("settings", ""))
    if "latest_weights" in saved:
        state.latest_weights = saved["latest_weights"]
    else:  # written by an ecode that kept only the best trial's policy
        state.latest_weights = latest_of_older_run(state, scheduler, trainer)
        if state.latest_weights is None and state.journal and config.get("final_policy") == "latest":
            raise CheckpointError(
                f"{run_dir} was checkpointed by an ecode that kept only the best trial's policy, and the best "
                "design trained again before other designs did: resume it with final_policy=best or final_policy=last"
            )
    log.info("resuming %s after %d trials (%d env steps)", run_dir, state.ledger.n_trials, state.ledger.env_steps)
    if "rung" in saved:  # checkpointed inside a trial group: the group goes on from there
        rung = saved["rung"]
        trainer.resume_group(rung["trainer"])
        state.rung_progress = {"ppo_iterations": rung["ppo_iterations"], "frames": rung["frames"]}
        state.rung_progress["elapsed_s"] = rung["trainer"]["elapsed_s"]
        log.info("the trials in progress go on after %d of their env steps", rung["frames"])
    return state


def save_rung_progress(ckpt_path: Path, progress: dict, ppo_iterations: int, frames: int) -> None:
    """Adds a trial group's progress (:attr:`PPOTrainer.on_checkpoint`'s snapshot) to the checkpoint of the
    search as it was when the group started, so that a resumed run asks for the same group and goes on from
    there; the checkpoint at the group's end replaces it."""
    saved = load_checkpoint(ckpt_path)
    saved["rung"] = {"trainer": progress, "ppo_iterations": ppo_iterations, "frames": frames}
    save_checkpoint(ckpt_path, saved)


def save_search(ckpt_path: Path, config: dict, scheduler, trainer, state: SearchState) -> None:
    """Checkpoints the whole search: what :func:`resume_search` reads back."""
    save_checkpoint(
        ckpt_path,
        {
            "version": CHECKPOINT_VERSION,
            "config": config,
            "scheduler": scheduler.state_dict(),
            "trainer": trainer.state_dict(),
            "rng": rng_state(),
            "ledger": asdict(state.ledger),
            "journal": state.journal,
            "best_weights": state.best_weights,
            "latest_weights": state.latest_weights,
            "settings": state.settings,
        },
    )


def trial_record(space, trial, result, first_iteration: int, end_iteration: int) -> dict:
    """The ``trials.jsonl`` line of a finished trial."""
    return {
        **trial.to_dict(),
        "design": space.as_dict(trial.design),
        "steps": result.steps,
        "score": _finite(result.score),
        "episodes": result.episodes,
        "num_envs": result.num_envs,
        "wall_time_s": round(result.wall_time_s, 4),
        "update_time_s": round(result.update_time_s, 4),
        "ppo_iterations": [first_iteration, end_iteration],
        "skipped_steps": result.skipped_steps,
        "failed": result.failed,
        "error": result.error,
    }


def tell_results(scheduler, space, trials, results, ledger: Ledger, logger, first_iteration: int) -> list[dict]:
    """Tells the scheduler each trial's score, counts it in ``ledger``, logs it; returns the journal records."""
    records = []
    for trial, result in zip(trials, results):
        scheduler.tell(trial, result.score)
        ledger.env_steps += result.steps
        records.append(trial_record(space, trial, result, first_iteration, ledger.ppo_iterations))
        if result.skipped_steps:
            log.warning(
                "trial %d skipped %d PPO minibatch steps whose gradient was not finite",
                trial.trial_id,
                result.skipped_steps,
            )
        if result.failed:
            ledger.n_failed += 1
            log.warning("trial %d failed and is scored -inf: %s", trial.trial_id, result.error)
        if logger is not None:
            for name, value in (
                ("score", result.score),
                ("steps", result.steps),
                ("env_steps", ledger.env_steps),
                ("wall_time_s", result.wall_time_s),
                *result.losses.items(),
            ):
                logger.log_scalar(f"trial/{name}", value, step=ledger.n_trials)
        ledger.n_trials += 1
    return records


def latest_of_older_run(state: SearchState, scheduler, trainer) -> dict | None:
    """The best design's latest policy for a checkpoint written before ``latest_weights`` was kept, where its
    journal shows which it is: the best trial's own if the best design never trained again, else its current
    policy if nothing else trained after it (its own per-design policy, or a shared UPN whose last trials were
    the best design's). None where neither holds."""
    if not state.journal or state.best_weights is None:
        return None
    best_trial, _ = scheduler.best()
    own = [t for t in state.journal if t["config_id"] == best_trial.config_id]
    if own[-1]["trial_id"] == best_trial.trial_id:
        return state.best_weights
    if trainer.policy_mode != "shared":
        return trainer.weights(best_trial.design, best_trial.config_id)
    ends = [t.get("ppo_iterations", [None, None])[1] for t in state.journal]
    if None not in ends and own[-1]["ppo_iterations"][1] == max(ends):
        return trainer.weights(best_trial.design, best_trial.config_id)
    return None


def kept_weights(cfg: DictConfig, state: SearchState) -> dict | None:
    """The policy kept for the best design (``best_policy.pt``): the best design's latest under
    ``final_policy=latest``, else the best trial's (``last`` evaluates the final policy, ``policy.pt``)."""
    return state.latest_weights if cfg.final_policy == "latest" else state.best_weights


def final_evaluation(cfg: DictConfig, scheduler, trainer, state: SearchState) -> tuple[list[float], str | None]:
    """Deterministic episodes of the best design under ``final_policy``'s policy: ``(returns, error)``, the
    error set (and no returns) when the design cannot be simulated."""
    best_trial, _ = scheduler.best()
    try:
        weights = None if cfg.final_policy == "last" else kept_weights(cfg, state)
        final = trainer.evaluate(
            best_trial.design, int(cfg.final_eval_episodes), key=best_trial.config_id, weights=weights
        )
    except DesignFailure as failure:  # every design failed: the search ran, its best cannot be shown
        log.warning("the final evaluation of the best design failed: %s", failure)
        return [], str(failure)
    return final, None


#: the two kept policies whose final returns every run records side by side (``final_returns_by_policy``)
COMPARED_POLICIES = ("best", "latest")


def _same_weights(a: dict, b: dict) -> bool:
    return a is b or all(
        a[part].keys() == b[part].keys() and all(torch.equal(a[part][k], b[part][k]) for k in a[part])
        for part in ("actor", "critic")
    )


def final_returns_by_policy(cfg: DictConfig, scheduler, trainer, state: SearchState, final: list[float]) -> dict:
    """The best design's final returns under ``best`` and under ``latest``, from the same start states, so that
    the committed runs can show which ``final_policy`` plays better; ``final`` is the evaluation already made
    under ``cfg.final_policy``. Empty where the run kept only one of the two, or its design could not be simulated
    (the final evaluation failed and no other is tried)."""
    kept = {"best": state.best_weights, "latest": state.latest_weights}
    if not final or any(weights is None for weights in kept.values()):
        return {}
    compared = {cfg.final_policy: final} if cfg.final_policy in kept else {}  # final_policy=last: play both
    same = _same_weights(kept["best"], kept["latest"])  # the best trial was the best design's last
    best_trial, _ = scheduler.best()
    for name in COMPARED_POLICIES:
        if name in compared:
            continue
        if same and compared:
            compared[name] = next(iter(compared.values()))
            continue
        compared[name] = trainer.evaluate(
            best_trial.design,
            int(cfg.final_eval_episodes),
            key=best_trial.config_id,
            weights=kept[name],
            same_starts=True,
        )
    return {name: compared[name] for name in COMPARED_POLICIES}


def run_summary(
    cfg: DictConfig,
    space,
    scheduler,
    state: SearchState,
    final: list[float],
    final_error: str | None,
    spu: int,
    wall_time_s: float,
) -> dict:
    """``summary.json``: the run's outcome."""
    best_trial, best_score = scheduler.best()
    ledger = state.ledger
    return {
        "env": cfg.env.name,
        "scheduler": cfg.scheduler.name,
        "policy_mode": cfg.scheduler.policy_mode,
        "final_policy": cfg.final_policy,
        "seed": int(cfg.seed),
        "best_design": space.as_dict(best_trial.design),
        "best_score": _finite(best_score),
        "best_trial": best_trial.trial_id,
        "final_return_mean": statistics.fmean(final) if final else None,
        "final_return_std": statistics.pstdev(final) if final else None,
        "final_returns": final,
        "final_error": final_error,
        "n_failed_trials": ledger.n_failed,
        "env_steps": ledger.env_steps,
        "budget_steps": int(cfg.budget.total_steps),
        "steps_per_unit": spu,
        "n_trials": ledger.n_trials,
        "search_wall_time_s": round(ledger.wall_time_s, 3),
        "wall_time_s": round(wall_time_s, 3),
    }


def write_results(run_dir: Path, cfg: DictConfig, summary: dict, scheduler, trainer, state: SearchState) -> None:
    """Writes the run's result files (see the module docstring), ``summary.json`` last."""
    best_trial, _ = scheduler.best()
    if cfg.env.name in robot_names():
        export_design_xml(cfg.env.name, best_trial.design, run_dir / "best_design.xml")
    (run_dir / "best_design.json").write_text(json.dumps(summary["best_design"], indent=2) + "\n")
    torch.save(trainer.state_dict(), run_dir / "policy.pt")
    kept = kept_weights(cfg, state)
    if kept is not None:
        torch.save(kept, run_dir / "best_policy.pt")
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


def render_best(run_dir: Path) -> None:
    """Records the best design under its policy; a failure is logged, never raised."""
    try:
        from ecode.render import render_run

        gif, png = render_run(run_dir)
        log.info("rendered the best design: %s, %s", gif, png)
    except Exception as error:  # noqa: BLE001 - a finished search must not fail for want of OpenGL
        log.warning("could not render the best design (%s): see python -m ecode.render --help", error)


class _Search:
    """The trial loop of one run: ask the scheduler, train, tell, journal, checkpoint."""

    def __init__(self, cfg: DictConfig, run_dir: Path, space, scheduler, trainer, spu: int, state: SearchState):
        self.cfg, self.run_dir, self.space, self.scheduler, self.trainer = cfg, run_dir, space, scheduler, trainer
        self.spu, self.state, self.config = spu, state, run_config(cfg)
        self.logger = make_logger(cfg.logger, run_dir)
        self.bar = None
        # The shared UPN can train all trials of a rung at once (one batched env, a
        # design per group of sub-envs); per-design policies go one trial at a time.
        self.together = bool(cfg.concurrent_trials) and trainer.policy_mode == "shared"
        self.rung_frames = 0  # env steps of the running rung already shown on the bar
        trainer.on_iteration = self.count_iteration
        trainer.on_checkpoint = self.save_progress
        trainer.checkpoint_interval_s = float(cfg.checkpoint_interval_s)

    def save_progress(self, progress: dict) -> None:
        """Checkpoints the running trial group's progress (see :func:`save_rung_progress`)."""
        save_rung_progress(self.run_dir / CHECKPOINT, progress, self.state.ledger.ppo_iterations, self.rung_frames)

    def count_iteration(self, metrics: dict[str, float]) -> None:
        """After each PPO iteration: log it, count it (each trial's span) and move the bar by its frames."""
        ledger = self.state.ledger
        if self.logger is not None:
            for name, value in metrics.items():
                self.logger.log_scalar(f"ppo/{name}", value, step=ledger.ppo_iterations)
        ledger.ppo_iterations += 1
        if self.bar is not None:
            frames = int(metrics.get("frames", 0))
            self.rung_frames += frames
            self.bar.update(frames)

    def run_rung(self, trials: list, journal_file) -> None:
        """Trains ``trials`` (together, or the one trial), then tells, journals and checkpoints them."""
        state, scheduler, trainer = self.state, self.scheduler, self.trainer
        tick, first_iteration = time.perf_counter(), state.ledger.ppo_iterations
        self.rung_frames = 0
        if state.rung_progress is not None:  # resumed inside this group: count what it had done
            state.ledger.ppo_iterations = state.rung_progress["ppo_iterations"]
            self.rung_frames = state.rung_progress["frames"]
            tick -= state.rung_progress["elapsed_s"]
            if self.bar is not None:
                self.bar.update(self.rung_frames)
            state.rung_progress = None
        results = trainer.train_many(
            [t.design for t in trials], trials[0].resource * self.spu, [t.config_id for t in trials]
        )
        records = tell_results(scheduler, self.space, trials, results, state.ledger, self.logger, first_iteration)
        state.ledger.wall_time_s += time.perf_counter() - tick
        state.journal.extend(records)
        best_trial, best_score = scheduler.best()
        if any(t.config_id == best_trial.config_id for t in trials):  # the best design trained in this group
            state.latest_weights = trainer.weights(best_trial.design, best_trial.config_id)
            if any(t.trial_id == best_trial.trial_id for t in trials):
                state.best_weights = state.latest_weights
        save_search(self.run_dir / CHECKPOINT, self.config, scheduler, trainer, state)
        release_free_memory()  # what the group's env and rollouts left
        for record in records:
            journal_file.write(json.dumps(record) + "\n")
        journal_file.flush()
        if self.bar is not None:  # the rest of the rung's steps: evaluation episodes, unused remainders
            self.bar.update(max(0, sum(r["steps"] for r in records) - self.rung_frames))
            self.bar.set_postfix(
                trials=state.ledger.n_trials, bracket=trials[-1].bracket, rung=trials[-1].rung, best=f"{best_score:.1f}"
            )

    def run(self) -> None:
        """Runs trials until the scheduler has none left; a Ctrl-C stops it after the next checkpoint."""
        cfg = self.cfg
        _write_journal(self.run_dir / JOURNAL_FILE, self.state.journal)
        with (
            _sigint_noted() as interrupted,
            frozen_between_groups(),
            open(self.run_dir / JOURNAL_FILE, "a") as journal_file,
            tqdm(
                total=int(cfg.budget.total_steps),
                initial=self.state.ledger.env_steps,
                unit="step",
                unit_scale=True,
                disable=not cfg.progress,
                desc=f"{cfg.env.name}/{cfg.scheduler.name}",
            ) as bar,
        ):
            self.bar = bar
            while trials := next_trials(self.scheduler, self.together):
                self.run_rung(trials, journal_file)
                if interrupted:  # a Ctrl-C that library code swallowed: stop now, after the checkpoint
                    raise KeyboardInterrupt
        self.bar = None


def check_run_settings(cfg: DictConfig) -> None:
    """Raises ValueError with one line naming the bad key if a run-level setting is out of its range, before any
    work (the env's, the scheduler's and PPO's settings are checked where they are built)."""
    if cfg.final_policy not in FINAL_POLICIES:
        raise ValueError(f"final_policy={cfg.final_policy!r} is invalid: choose from {', '.join(FINAL_POLICIES)}")
    if not cfg.checkpoint_interval_s >= 0:
        raise ValueError(
            f"checkpoint_interval_s={cfg.checkpoint_interval_s} is invalid: must be seconds >= 0 "
            "(0: after every PPO iteration)"
        )
    if not 0 <= cfg.seed < 2**32:  # numpy's and torch's seeds
        raise ValueError(f"seed={cfg.seed} is invalid: must be an integer in [0, 2**32 - 1]")
    if cfg.torch_threads < 1:
        raise ValueError(f"torch_threads={cfg.torch_threads} is invalid: must be an integer >= 1")
    if cfg.final_eval_episodes < 1:
        raise ValueError(f"final_eval_episodes={cfg.final_eval_episodes} is invalid: must be an integer >= 1")


def run(cfg: DictConfig, run_dir: str | Path, settings: str = "") -> dict:
    """Run one co-design search and write its results to ``run_dir``; returns the summary.

    ``settings`` names the run's non-default settings (Hydra's ``override_dirname``, as its directory
    does); ``summary.json`` records it, and ``ecode.report`` groups runs by it.

    After every completed trial (every rung, when a rung's trials train
    together) the whole search state is checkpointed to
    ``run_dir/checkpoint.pt``; inside a trial group, its progress is added
    every ``checkpoint_interval_s`` seconds. If that file exists the run
    continues from it (same config required) and ends as if it had never
    stopped; the work since the last checkpoint is done again. Trials collected
    with TorchRL's collector (``ppo.collector=torchrl``) checkpoint only at their end.
    """
    start = time.perf_counter()
    check_run_settings(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    with run_dir_lock(run_dir):
        return _run_in(cfg, run_dir, settings, start)


def _run_in(cfg: DictConfig, run_dir: Path, settings: str, start: float) -> dict:
    """The search of :func:`run` in ``run_dir``, which this process holds."""
    torch.set_num_threads(int(cfg.torch_threads))
    seed_everything(int(cfg.seed))
    space, scheduler, trainer, spu = build(cfg)
    state = resume_search(run_dir / CHECKPOINT, run_config(cfg), scheduler, trainer, settings)
    if not (run_dir / CHECKPOINT).exists():  # the state the first trial group's progress checkpoints build on
        save_search(run_dir / CHECKPOINT, run_config(cfg), scheduler, trainer, state)
    _Search(cfg, run_dir, space, scheduler, trainer, spu, state).run()
    trainer.close()  # ppo.overlap's collector process (the final evaluation runs here)
    final, final_error = final_evaluation(cfg, scheduler, trainer, state)
    summary = run_summary(cfg, space, scheduler, state, final, final_error, spu, time.perf_counter() - start)
    summary["final_returns_by_policy"] = final_returns_by_policy(cfg, scheduler, trainer, state, final)
    summary["settings"] = state.settings  # a resumed run keeps the settings it started with
    write_results(run_dir, cfg, summary, scheduler, trainer, state)
    if cfg.get("render"):
        render_best(run_dir)
    return summary


class RunDirInUseError(ValueError):
    """A run refused because another process holds its directory (a refusal, shown as one line like bad input)."""


@contextlib.contextmanager
def run_dir_lock(run_dir: Path):
    """Holds ``run_dir/.lock`` for one run; a second run in the same directory stops with a clear error.

    Two processes resuming one checkpoint would interleave their trials and overwrite each other's results.
    The lock is an OS file lock, released when the process ends however it ends; where ``fcntl`` is missing
    (Windows) runs go unguarded.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - POSIX only
        yield
        return
    with open(run_dir / LOCK_FILE, "a+") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            holder = lock.read().strip() or "unknown"
            raise RunDirInUseError(
                f"{run_dir} is in use by another run (pid {holder}): wait for it to end, or give this run "
                "another directory"
            ) from None
        lock.seek(0)
        lock.truncate()
        lock.write(str(os.getpid()))
        lock.flush()
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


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
