import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from ecode.envs import (
    AcrobotEnv,
    CartPoleEnv,
    DesignConditioning,
    env_names,
    get_design_space,
    make_env,
)
from ecode.envs.registry import ENVS, register_env


@pytest.mark.parametrize("name, cls", [("cartpole", CartPoleEnv), ("acrobot", AcrobotEnv)])
def test_make_env(name, cls):
    env = make_env(name, num_envs=3, seed=0)
    assert isinstance(env, TransformedEnv) and isinstance(env.base_env, cls)
    assert isinstance(env.transform, DesignConditioning)
    assert env.batch_size == (3,)
    space = get_design_space(name)
    assert space is cls.design_space
    check_env_specs(env)
    td = env.reset()
    torch.testing.assert_close(td["design"], space.normalize(space.default).expand(3, space.dim))


def test_make_env_design_and_kwargs():
    env = make_env("cartpole", design=[[0.2], [0.4]], num_envs=2, seed=0, shaped=False, max_episode_steps=7)
    assert env.base_env.design[:, 0].tolist() == pytest.approx([0.2, 0.4])
    td = env.rollout(3)
    assert (td["next", "reward"] == 1.0).all()
    assert env.base_env.max_episode_steps == 7
    a = make_env("acrobot", seed=1, num_envs=2).reset()["observation"]
    b = make_env("acrobot", seed=1, num_envs=2).reset()["observation"]
    assert torch.equal(a, b)


def test_names_and_errors():
    assert env_names() == (
        "acrobot",
        "ant",
        "ant_broken",
        "cartpole",
        "half_cheetah",
        "hopper",
        "humanoid",
        "max_humanoid",
        "swimmer",
        "walker2d",
    )
    with pytest.raises(ValueError, match="unknown env 'foo': choose from acrobot, ant, ant_broken, cartpole"):
        make_env("foo")
    with pytest.raises(ValueError, match="unknown env 'foo'"):
        get_design_space("foo")
    with pytest.raises(ValueError, match="num_envs=0 is invalid: must be an integer >= 1"):
        make_env("cartpole", num_envs=0)
    with pytest.raises(ValueError, match="num_envs=2.5 is invalid"):
        make_env("cartpole", num_envs=2.5)
    with pytest.raises(ValueError, match=r"'pole_length' = 4.0 is outside \[0.1, 3.0\]"):
        make_env("cartpole", design=[4.0])
    with pytest.raises(ValueError, match="expects 4"):
        make_env("acrobot", design=[1.0])
    with pytest.raises(ValueError, match="design shape"):
        make_env("cartpole", design=[[0.5]] * 3, num_envs=2)


def test_register_env():
    try:
        register_env("cartpole-short", lambda **kw: CartPoleEnv(max_episode_steps=5, **kw), CartPoleEnv.design_space)
        env = make_env("cartpole-short", num_envs=2, seed=0)
        assert env.base_env.max_episode_steps == 5
        with pytest.raises(ValueError, match="already registered"):
            register_env("cartpole-short", CartPoleEnv, CartPoleEnv.design_space)
    finally:
        ENVS.pop("cartpole-short", None)
