"""The run configuration's schema, registered with Hydra, and the one way to compose it.

Every setting has one source of truth. :class:`RunConfig` (with
:class:`~ecode.upn.PPOConfig` for ``ppo``) holds each key's type and base
default, and is registered in Hydra's ``ConfigStore`` as ``ecode_schema``, the
first entry of ``conf/config.yaml``'s defaults. The YAML files only override it
(``conf/ppo/mujoco.yaml``: the locomotion settings; ``conf/ppo/<env>.yaml``: one
env's). So OmegaConf checks every value's type as it is composed and names the
key of a bad one, and :func:`compose` gives the Python API exactly what
``python -m ecode.train`` runs.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from omegaconf import MISSING, DictConfig, OmegaConf

from ecode.cores import resolve_nthread
from ecode.upn.config import PPOConfig

__all__ = [
    "CONF",
    "SETTINGS_EXCLUDED",
    "BudgetConfig",
    "EnvConfig",
    "RunConfig",
    "SchedulerConfig",
    "compose",
    "run_dir_suffix",
    "MAX_SUFFIX",
    "check_overrides",
    "config_error",
]

CONF = Path(__file__).parent / "conf"
MAX_SUFFIX = 120  # characters a run directory's name gives its settings
#: overrides that a run's directory does not name: they pick the directory's other parts (env, scheduler, seed),
#: or change how a run is shown or how fast it goes, never its numbers
SETTINGS_EXCLUDED = (
    "env",
    "scheduler",
    "seed",
    "resume",
    "progress",
    "logger",
    "render",
    "checkpoint_interval_s",
    "env.nthread",
    "torch_threads",
    "hydra/launcher",
)


@dataclass
class EnvConfig:
    """``env``: which env, its budget, and how it is simulated."""

    name: str = MISSING
    budget_steps: int = MISSING
    backend: Optional[str] = None  # MuJoCo robots: batched | gymnasium | warp; None for classic control
    nthread: Union[int, str] = 1  # backend=batched: threads stepping the physics, or auto (the cores it may use)
    robot: Optional[str] = None  # env=robot: the robot YAML
    #: the run's ``final_policy`` unless one is given: best | latest | last (see RunConfig.final_policy)
    final_policy: str = "best"
    kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass
class SchedulerConfig:
    """``scheduler``: the search, as a Hydra ``_target_`` node, and whether its trials share one UPN."""

    name: str = MISSING
    policy_mode: str = "shared"
    search: Any = MISSING


@dataclass
class BudgetConfig:
    total_steps: int = MISSING


@dataclass
class RunConfig:
    """The whole run: ``conf/config.yaml`` composed with the ``env``, ``scheduler`` and ``ppo`` groups."""

    env: EnvConfig = field(default_factory=EnvConfig)
    scheduler: SchedulerConfig = field(default_factory=SchedulerConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    seed: int = 0
    budget: BudgetConfig = field(default_factory=BudgetConfig)  # total_steps: env steps for the whole search
    final_eval_episodes: int = 10  # deterministic episodes of the best design for summary.json
    #: best: the policy as it was when the best trial ended (the paper's best design-policy pair) | latest: as it
    #: was when the best design's last trial ended (its best trial's, or a later one's) | last: the final one.
    #: conf/config.yaml takes it from the env (env.final_policy)
    final_policy: str = "best"
    concurrent_trials: bool = True  # shared UPN: train the trials of a rung together, in one batched env
    torch_threads: int = 1  # small MLPs on few cores train fastest on one thread
    #: where the policy, the PPO update and the collector's tensors live (and the physics, on env.backend=warp):
    #: cpu | cuda | cuda:N
    device: str = "cpu"
    progress: bool = True  # tqdm bar (env steps, trials, best score)
    logger: Optional[str] = "csv"  # TorchRL logger for per-trial metrics: csv | tensorboard | wandb | mlflow | ""
    render: bool = False  # at the end, record the best design under its policy (best_design.gif, designs.png)
    resume: Optional[str] = None  # a run directory to continue (default: the run's own, if it holds a checkpoint)
    #: seconds of training between checkpoints inside a trial group (0: after every PPO iteration); a kill
    #: loses at most this much work, and each checkpoint writes the group's env state and policy
    checkpoint_interval_s: float = 60.0


ConfigStore.instance().store(name="ecode_schema", node=RunConfig)


def run_dir_suffix(override_dirname: str) -> str:
    """What a run directory's name adds for its non-default settings (Hydra's ``override_dirname``, less
    :data:`SETTINGS_EXCLUDED`): ``""`` for none, else ``","`` and the overrides. Past
    :data:`MAX_SUFFIX` characters the overrides are cut and a hash of the whole is added, so that a name stays
    within file systems' 255-byte limit and still differs from every other setting's.

    Examples:
        >>> run_dir_suffix(""), run_dir_suffix("ppo.lr=0.01")
        ('', ',ppo.lr=0.01')
        >>> len(run_dir_suffix("ppo.lr=0.01," * 20)) == MAX_SUFFIX
        True
    """
    if not override_dirname:
        return ""
    suffix = f",{override_dirname}"
    if len(suffix) <= MAX_SUFFIX:
        return suffix
    digest = hashlib.sha1(override_dirname.encode()).hexdigest()[:10]
    return f"{suffix[: MAX_SUFFIX - 11]}~{digest}"


OmegaConf.register_new_resolver("ecode_suffix", run_dir_suffix, replace=True)
# hydra.job.config.override_dirname.exclude_keys: the keys a run directory does not name
OmegaConf.register_new_resolver("ecode_settings_excluded", lambda: list(SETTINGS_EXCLUDED), replace=True)
# hydra.run.dir: the resume= directory when one is given, else the default run directory
OmegaConf.register_new_resolver("ecode_run_dir", lambda resume, default: resume or default, replace=True)


def config_error(error: BaseException) -> str:
    """One line for an error Hydra or OmegaConf raised while composing: the bad key and value and what is wrong.

    Hydra wraps OmegaConf's error (which knows the key) in a multi-line composition error; this walks the
    chain to the innermost error that names a key.
    """
    cause: BaseException | None = error
    found = None
    while cause is not None:
        if getattr(cause, "full_key", None):
            found = cause
        cause = cause.__cause__ or cause.__context__
    if found is None:
        return " ".join(str(error).split())
    message = str(found).splitlines()[0].strip()
    value = getattr(found, "value", None)
    key = found.full_key
    if "not in" in message or "Key '" in message:
        return f"{key} is not a setting: {message}"
    shown = f"{key}={value}" if value is not None else key
    return f"{shown} is invalid: {message}"


def compose(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The run config that ``python -m ecode.train <overrides>`` composes (without Hydra's own ``hydra`` node).

    Examples:
        >>> cfg = compose(["env=hopper", "ppo.lr=1e-4"])
        >>> cfg.env.backend, cfg.ppo.lr, cfg.ppo.epochs
        ('batched', 0.0001, 10)
    """
    overrides = list(overrides)
    if GlobalHydra.instance().is_initialized():  # inside a Hydra app, or a compose left open
        return hydra_compose(config_name="config", overrides=overrides)
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return hydra_compose(config_name="config", overrides=overrides)


def check_overrides(overrides: list[str] | tuple[str, ...]) -> None:
    """Raises ValueError with one line naming the bad key if ``overrides`` do not compose, or give PPO settings
    :class:`~ecode.upn.PPOConfig` refuses (Hydra's own ``hydra.*`` overrides are left to Hydra)."""
    try:
        cfg = compose([o for o in overrides if not o.lstrip("+~").startswith("hydra")])
    except Exception as error:  # noqa: BLE001 - Hydra and OmegaConf raise several types; each becomes one line
        raise ValueError(config_error(error)) from error
    PPOConfig.from_config(cfg.ppo)
    try:
        resolve_nthread(cfg.env.nthread)
    except ValueError as error:
        raise ValueError(f"env.{error}") from None
    check_device(cfg.device)


def check_device(device: str):
    """``device`` as a ``torch.device``, or ValueError in one line naming ``device`` and what is allowed.

    Examples:
        >>> check_device("cpu")
        device(type='cpu')
    """
    import torch  # here, not at the top: composing a config needs no torch

    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"device={device!r} is invalid: choose cpu, cuda or cuda:N") from None
    if parsed.type not in ("cpu", "cuda"):
        raise ValueError(f"device={device!r} is invalid: choose cpu, cuda or cuda:N")
    if parsed.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if (parsed.index or 0) >= count:
            raise ValueError(
                f"device={device!r} is invalid: this torch ({torch.__version__}) sees {count} CUDA device(s); "
                "use device=cpu"
            )
    return parsed
