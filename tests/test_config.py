"""One source of truth: the Python defaults are what the CLI composes, and every bad value names its key."""

import pytest
from omegaconf import OmegaConf

from ecode.config import check_overrides, compose
from ecode.cores import resolve_nthread
from ecode.envs import make_env
from ecode.envs.mujoco import robot_names
from ecode.train import group_choices
from ecode.upn import PPOConfig

ENVS = [e for e in group_choices("env") if e != "robot"]  # env=robot needs a user's robot YAML
SCHEDULERS = group_choices("scheduler")


@pytest.mark.parametrize("env", ENVS)
@pytest.mark.parametrize("scheduler", SCHEDULERS)
def test_every_env_and_scheduler_composes_and_python_gets_the_same_ppo_settings(env, scheduler):
    cfg = compose([f"env={env}", f"scheduler={scheduler}"])
    assert PPOConfig.from_config(cfg.ppo) == PPOConfig.for_env(env)
    assert cfg.budget.total_steps == cfg.env.budget_steps


@pytest.mark.parametrize("env", [e for e in ENVS if e in robot_names()])
def test_make_env_builds_the_backend_the_cli_runs(env):
    cfg = compose([f"env={env}"])
    base = make_env(env, num_envs=4).base_env
    assert base.backend == cfg.env.backend
    assert getattr(base, "nthread", None) == min(resolve_nthread(cfg.env.nthread), 4)


def test_the_classic_control_ppo_settings_are_the_dataclass_defaults():
    assert PPOConfig.for_env("acrobot") == PPOConfig()


def _typed_leaves(node, prefix=""):
    """``(key, value)`` of every int, float and bool leaf of a composed config."""
    for key in node:
        value = node[key] if not OmegaConf.is_missing(node, key) else None
        full = f"{prefix}{key}"
        if OmegaConf.is_dict(value):
            yield from _typed_leaves(value, f"{full}.")
        # scheduler.search and env.kwargs are the scheduler's and env's own arguments, checked as they are built
        elif isinstance(value, (bool, int, float)) and not full.startswith(("scheduler.search", "env.kwargs")):
            yield full, value


@pytest.mark.parametrize("env", ["cartpole", "hopper"])
def test_a_value_of_the_wrong_type_names_its_key_for_every_key(env):
    cfg = compose([f"env={env}"])
    leaves = list(_typed_leaves(cfg))
    assert len(leaves) >= 25
    for key, value in leaves:
        with pytest.raises(ValueError, match=rf"^{key}='?notanumber'? is invalid: "):
            check_overrides([f"env={env}", f"{key}=notanumber"])


def test_an_unknown_key_is_named():
    with pytest.raises(ValueError, match=r"^ppo.lrr is not a setting"):
        check_overrides(["ppo.lrr=3"])


@pytest.mark.parametrize("env", ENVS)
def test_the_env_names_the_final_policy_and_an_override_wins(env):
    # MuJoCo envs score trials on training episodes, so they play the best design's latest policy
    expected = "latest" if env in robot_names() else "best"
    assert compose([f"env={env}"]).final_policy == expected
    assert compose([f"env={env}", "final_policy=last"]).final_policy == "last"
