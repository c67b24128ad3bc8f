"""Command line entry point: ``python -m ecode.train env=cartpole scheduler=ecode``.

Hydra composes ``conf/config.yaml`` with the groups ``env/``, ``scheduler/`` and
``ppo/``; every key can be overridden on the command line, and ``-m`` sweeps
(``-m seed=0,1,2 scheduler=random_search,hyperband,ecode``) run one search per
combination, each in its own directory.
"""
from __future__ import annotations

import logging
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ecode.runner import run

log = logging.getLogger("ecode")


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg: DictConfig) -> dict:
    run_dir = HydraConfig.get().runtime.output_dir
    try:
        summary = run(cfg, run_dir)
    except ValueError as error:  # bad input: one line, no traceback
        print(f"ecode: error: {error}", file=sys.stderr)
        sys.exit(2)
    nan = float("nan")
    log.info(
        "best design %s score %.2f | final return %.2f ± %.2f | %d env steps in %.1f s -> %s",
        summary["best_design"], nan if summary["best_score"] is None else summary["best_score"],
        nan if summary["final_return_mean"] is None else summary["final_return_mean"],
        nan if summary["final_return_std"] is None else summary["final_return_std"],
        summary["env_steps"], summary["wall_time_s"], run_dir,
    )
    return summary


if __name__ == "__main__":
    main()
