"""The notebook API: one search from Python, on the same code path as ``python -m ecode.train``.

:func:`run` composes the run config with Hydra's compose API (:func:`ecode.config.compose`, the
same files and schema the CLI composes), runs it with :func:`ecode.runner.run` in the directory
the CLI would use, and returns a :class:`RunResult`. The same call again resumes a run that was cut
off (and, on a finished run, trains nothing more and evaluates its best design again).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from ecode.config import SETTINGS_EXCLUDED, check_overrides, compose, run_dir_suffix
from ecode.rundata import read_trials

__all__ = ["RunResult", "default_run_dir", "load_result", "run"]


@dataclass
class RunResult:
    """A finished search: its best design, final return, trial table and files.

    ``trials`` is one dict per trial (the lines of ``trials.jsonl``); :meth:`trials_frame`
    gives them as a pandas ``DataFrame``.
    """

    run_dir: Path
    summary: dict
    trials: list[dict] = field(default_factory=list)

    @property
    def best_design(self) -> dict[str, float]:
        return self.summary["best_design"]

    @property
    def best_score(self) -> float | None:
        return self.summary["best_score"]

    @property
    def final_return(self) -> float | None:
        """Mean return of the best design's final deterministic episodes."""
        return self.summary["final_return_mean"]

    @property
    def paths(self) -> dict[str, Path]:
        """The run's result files that exist, by name (``summary``, ``trials``, ``best_policy``, ...)."""
        names = {
            "summary": "summary.json",
            "trials": "trials.jsonl",
            "best_design": "best_design.json",
            "best_design_xml": "best_design.xml",
            "policy": "policy.pt",
            "best_policy": "best_policy.pt",
            "checkpoint": "checkpoint.pt",
            "gif": "best_design.gif",
            "designs": "designs.png",
        }
        return {k: self.run_dir / v for k, v in names.items() if (self.run_dir / v).exists()}

    def trials_frame(self) -> Any:
        """The trial table as a pandas ``DataFrame`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as error:
            raise ImportError(
                "RunResult.trials_frame needs pandas: pip install pandas "
                "(RunResult.trials holds the same table as a list of dicts)"
            ) from error
        return pd.DataFrame(self.trials)


def settings_dirname(overrides: list[str] | tuple[str, ...]) -> str:
    """Hydra's ``override_dirname`` of ``overrides`` as ``conf/config.yaml`` configures it: the ``key=value``
    overrides not in :data:`~ecode.config.SETTINGS_EXCLUDED`, sorted, joined by commas.

    Examples:
        >>> settings_dirname(["seed=3", "ppo.lr=0.01", "env=hopper", "budget.total_steps=9000"])
        'budget.total_steps=9000,ppo.lr=0.01'
    """
    kept = [o for o in overrides if o.partition("=")[0].lstrip("+~") not in SETTINGS_EXCLUDED]
    return ",".join(sorted(kept))


def default_run_dir(cfg: DictConfig, overrides: list[str] | tuple[str, ...] = (), root: str | Path = ".") -> Path:
    """The directory ``python -m ecode.train <overrides>`` run from ``root`` writes to."""
    name = f"seed{cfg.seed}{run_dir_suffix(settings_dirname(overrides))}"
    return Path(root) / "runs" / cfg.env.name / cfg.scheduler.name / name


def load_result(run_dir: str | Path) -> RunResult:
    """The :class:`RunResult` of a finished run directory (one with ``summary.json``)."""
    run_dir = Path(run_dir)
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        raise ValueError(f"{run_dir} holds no summary.json: it is not a finished run")
    return RunResult(run_dir, json.loads(summary_path.read_text()), read_trials(run_dir))


def run(
    env: str = "cartpole",
    scheduler: str = "ecode",
    seed: int = 0,
    overrides: list[str] | tuple[str, ...] = (),
    run_dir: str | Path | None = None,
    progress: bool = False,
) -> RunResult:
    """Runs one co-design search, as ``python -m ecode.train env=<env> scheduler=<scheduler> seed=<seed>
    <overrides>`` would, and returns its result.

    Args:
        env: an env of ``conf/env/``.
        scheduler: a scheduler of ``conf/scheduler/``.
        seed: the run's seed.
        overrides: any other Hydra overrides, e.g. ``["ppo.lr=3e-4", "budget.total_steps=200_000"]``.
        run_dir: where the run writes (default: the CLI's directory for these overrides, under the current one).
        progress: show the progress bar.

    Raises:
        ValueError: an override that does not compose, or a bad value, with one line naming it.

    Examples:
        >>> import tempfile
        >>> tiny = ["scheduler.search.max_resource=3", "ppo.num_envs=2", "ppo.frames_per_batch=64",
        ...         "ppo.min_steps_per_env=32", "budget.total_steps=1600", "ppo.score=train", "final_eval_episodes=2",
        ...         "logger="]
        >>> result = run("cartpole", seed=0, overrides=tiny, run_dir=tempfile.mkdtemp())
        >>> sorted(result.best_design), len(result.trials) > 0, result.final_return is not None
        (['pole_length'], True, True)
    """
    from ecode.runner import run as run_search  # torch and the envs: imported when a search runs

    args = [f"env={env}", f"scheduler={scheduler}", f"seed={seed}", *overrides]
    check_overrides(args)
    cfg = compose([*args, f"progress={str(progress).lower()}"])
    directory = Path(run_dir) if run_dir is not None else default_run_dir(cfg, overrides)
    run_search(cfg, directory, settings=settings_dirname(overrides))
    return load_result(directory)
