import functools

import pytest
import torch
from torchrl.envs import Compose, SerialEnv, StepCounter, TransformedEnv
from torchrl.envs.libs.gym import GymEnv
from torchrl.envs.utils import check_env_specs

from ecode.envs import AcrobotEnv, CartPoleEnv, DesignConditioning, make_env

SPACE = CartPoleEnv.design_space


def test_check_env_specs_single_env():
    env = TransformedEnv(GymEnv("CartPole-v1"), DesignConditioning(SPACE, [1.0]))
    check_env_specs(env)
    td = env.reset()
    assert td["design"].shape == (1,)
    torch.testing.assert_close(td["design"], SPACE.normalize([1.0]))
    assert env.observation_spec["design"].shape == (1,)


def test_check_env_specs_batched_env():
    env = TransformedEnv(CartPoleEnv(4, seed=0), DesignConditioning(SPACE))
    check_env_specs(env)
    spec = env.observation_spec["design"]
    assert spec.shape == (4, 1) and spec.dtype == torch.float32
    assert spec.space.low.min() == -1 and spec.space.high.max() == 1


def test_check_env_specs_serial_env():
    env = SerialEnv(2, functools.partial(make_env, "cartpole", seed=0))
    check_env_specs(env)
    assert env.reset()["design"].shape == (2, 1, 1)
    outer = TransformedEnv(SerialEnv(2, functools.partial(CartPoleEnv, 3)), DesignConditioning(SPACE))
    check_env_specs(outer)
    assert outer.reset()["design"].shape == (2, 3, 1)


def test_design_entry_at_reset_and_steps():
    designs = torch.tensor([[0.1], [0.5], [3.0]])
    env = TransformedEnv(CartPoleEnv(3, seed=0), DesignConditioning(SPACE, designs))
    expected = SPACE.normalize(designs)
    torch.testing.assert_close(env.reset()["design"], expected)
    td = env.rollout(10, break_when_any_done=False)
    torch.testing.assert_close(td["next", "design"], expected.unsqueeze(1).expand(3, 10, 1))
    torch.testing.assert_close(td["design"], expected.unsqueeze(1).expand(3, 10, 1))
    # constructor design is pushed to the physics
    torch.testing.assert_close(env.base_env.design, designs)


def test_set_design_env_ids_forwards_to_physics():
    env = make_env("cartpole", num_envs=4, seed=0)
    env.reset()
    env.transform.set_design([2.0], env_ids=[1, 3])
    assert env.transform.design[:, 0].tolist() == [0.5, 2.0, 0.5, 2.0]
    assert env.base_env.length.tolist() == [0.5, 2.0, 0.5, 2.0]
    td = env.rollout(2, break_when_any_done=False)
    torch.testing.assert_close(td["next", "design"][:, -1], SPACE.normalize([[0.5], [2.0], [0.5], [2.0]]))
    env.transform.set_design(torch.tensor([[0.3], [0.4]]), env_ids=torch.tensor([0, 2]))
    assert env.base_env.design[:, 0].tolist() == pytest.approx([0.3, 2.0, 0.4, 2.0])
    # a bool mask works too
    env.transform.set_design([1.0], env_ids=torch.tensor([True, False, False, False]))
    assert env.base_env.design[0, 0] == 1.0


def test_design_set_on_base_env_is_adopted():
    env = TransformedEnv(CartPoleEnv(2, design=[2.0], seed=0), DesignConditioning(SPACE))
    # design=None adopts the base env's design
    torch.testing.assert_close(env.reset()["design"], SPACE.normalize([[2.0], [2.0]]))
    env.set_design([0.1], [0])  # TransformedEnv forwards to the base env
    td = env.rollout(1)
    torch.testing.assert_close(td["next", "design"][:, 0], SPACE.normalize([[0.1], [2.0]]))
    assert env.transform.design[:, 0].tolist() == pytest.approx([0.1, 2.0])


def test_in_compose_and_acrobot():
    space = AcrobotEnv.design_space
    env = TransformedEnv(AcrobotEnv(2, seed=0), Compose(StepCounter(), DesignConditioning(space, out_key="theta")))
    check_env_specs(env)
    env.transform[1].set_design([2.0, 0.1, 1.0, 1.0], env_ids=[0])
    torch.testing.assert_close(env.base_env.design[0], torch.tensor([2.0, 0.1, 1.0, 1.0]))
    td = env.rollout(2)
    expected = torch.tensor([1.0, -1.0, 0.9 / 1.9 * 2 - 1, 0.9 / 1.9 * 2 - 1])
    torch.testing.assert_close(td["next", "theta"][0, -1], expected)
    torch.testing.assert_close(td["next", "theta"][1, -1], space.normalize(space.default))


def test_invalid_design_raises():
    with pytest.raises(ValueError, match="pole_length"):
        DesignConditioning(SPACE, [9.0])
    with pytest.raises(ValueError, match="expects 1"):
        DesignConditioning(SPACE, [0.5, 0.5])
    with pytest.raises(ValueError, match="DesignSpace"):
        DesignConditioning({"pole_length": (0.1, 3.0)})
    env = make_env("cartpole", num_envs=2)
    env.reset()
    before = env.base_env.design.clone()
    with pytest.raises(ValueError, match=r"'pole_length' = 0.01 is outside \[0.1, 3.0\]"):
        env.transform.set_design([0.01], env_ids=[0])
    with pytest.raises(ValueError, match="design shape"):
        env.transform.set_design([[0.5], [0.5], [0.5]])
    with pytest.raises(ValueError, match="out of range"):
        env.transform.set_design([0.5], env_ids=[5])
    assert torch.equal(env.base_env.design, before)
    with pytest.raises(ValueError, match="batch"):
        TransformedEnv(CartPoleEnv(3), DesignConditioning(SPACE, [[0.5], [0.6]])).reset()
