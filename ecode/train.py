"""Command line entry point: ``python -m ecode.train env=cartpole scheduler=ecode``.

Hydra composes ``conf/config.yaml`` with the groups ``env/``, ``scheduler/`` and
``ppo/``; every key can be overridden on the command line, and ``-m`` sweeps
(``-m seed=0,1,2 scheduler=random_search,hyperband,ecode``) run one search per
combination, each in its own directory.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from ecode.checkpoint import load_checkpoint
from ecode.config import CONF, check_overrides  # importing it registers the schema and the run directory resolvers
from ecode.runner import CHECKPOINT, VOLATILE_KEYS, run

log = logging.getLogger("ecode")
GROUPS = ("env", "scheduler", "ppo")


def group_choices(group: str) -> list[str]:
    """The options of a config group (``conf/<group>/*.yaml``)."""
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def check_group_overrides(argv: list[str]) -> None:
    """Raises ValueError for a config-group override (``env=...``) naming an option that does not exist.

    Hydra would answer with a multi-line error and a traceback hint; this names
    the bad value and what is allowed. Sweeps (``env=a,b``) are checked value by
    value; sweep functions (``choice(...)``) are left to Hydra.
    """
    for arg in argv:
        group, sep, value = arg.lstrip("+~").partition("=")
        if not sep or group not in GROUPS or "(" in value or value.startswith("$"):
            continue
        allowed = group_choices(group)
        for option in value.split(","):
            if option not in allowed:
                raise ValueError(f"{group}={option} is unknown: choose from {', '.join(allowed)}")


def _adopt_resumed_config(cfg: DictConfig, run_dir: str) -> DictConfig:
    """With ``resume=<dir>`` and no other overrides, the run continues with its own config."""
    overrides = [
        o
        for o in HydraConfig.get().overrides.task
        if not o.startswith(("hydra.", *(f"{key}=" for key in VOLATILE_KEYS)))
    ]
    checkpoint = Path(run_dir) / CHECKPOINT
    if overrides or not checkpoint.exists():
        return cfg
    saved = OmegaConf.create(load_checkpoint(checkpoint)["config"])
    for key in VOLATILE_KEYS:  # how this command shows and checkpoints the run, not what it computes
        saved[key] = cfg[key]
    OmegaConf.save(saved, Path(run_dir) / ".hydra" / "config.yaml")
    return saved


@hydra.main(version_base=None, config_path="conf", config_name="config")
def _main(cfg: DictConfig) -> dict:
    run_dir = HydraConfig.get().runtime.output_dir
    try:
        if cfg.get("resume"):
            if not (Path(cfg.resume) / CHECKPOINT).exists():
                raise ValueError(f"resume={cfg.resume} is invalid: it holds no {CHECKPOINT} to resume from")
            cfg = _adopt_resumed_config(cfg, run_dir)
        summary = run(cfg, run_dir, settings=HydraConfig.get().job.override_dirname)
    except ValueError as error:  # bad input: one line, no traceback
        print(f"ecode: error: {error}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print(
            f"ecode: interrupted: {run_dir}/{CHECKPOINT} holds the search up to its last completed trial; "
            "run the same command again to resume",
            file=sys.stderr,
        )
        sys.exit(130)
    nan = float("nan")
    log.info(
        "best design %s score %.2f | final return %.2f ± %.2f | %d env steps in %.1f s -> %s",
        summary["best_design"],
        nan if summary["best_score"] is None else summary["best_score"],
        nan if summary["final_return_mean"] is None else summary["final_return_mean"],
        nan if summary["final_return_std"] is None else summary["final_return_std"],
        summary["env_steps"],
        summary["wall_time_s"],
        run_dir,
    )
    return summary


def main() -> None:
    """``python -m ecode.train [overrides]``: checks the group choices, then runs Hydra."""
    try:
        check_group_overrides(sys.argv[1:])
        if not {"-m", "--multirun"} & set(sys.argv[1:]):  # a sweep's values are checked by each of its jobs
            check_overrides([a for a in sys.argv[1:] if not a.startswith("-")])
    except ValueError as error:
        print(f"ecode: error: {error}", file=sys.stderr)
        sys.exit(2)
    _main()


if __name__ == "__main__":
    main()
