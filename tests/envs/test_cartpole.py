import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from ecode.envs import CartPoleEnv

from ._helpers import assert_batch_matches_singles, step, step_both


def _gym():
    env = gym.make("CartPole-v1").unwrapped
    env.reset(seed=0)
    return env


def test_parity_with_gymnasium():
    g = _gym()
    env = CartPoleEnv(1, shaped=False, seed=0)
    rng = np.random.default_rng(0)

    def sync():
        s = rng.uniform(-0.05, 0.05, size=4)
        g.state = s.copy()
        g.steps_beyond_terminated = None
        env.state[0] = torch.from_numpy(s)

    sync()
    n_term = 0
    for _ in range(300):
        out, terminated = step_both(g, env, int(rng.integers(2)))
        # the float64 state matches gymnasium's exactly (same operations)
        np.testing.assert_array_equal(env.state[0].numpy(), np.asarray(g.state))
        if terminated:
            n_term += 1
            sync()
    assert n_term > 3


def test_shaped_reward():
    env = CartPoleEnv(2, design=[[0.5], [2.0]], reward_target=1.425, reward_width=1.0, seed=0)
    env.reset()
    out = step(env, [0, 1])
    expected = [math.exp(-(((length - 1.425) / 1.0) ** 2)) for length in (0.5, 2.0)]
    torch.testing.assert_close(out["reward"][:, 0], torch.tensor(expected))
    assert out["reward"].shape == (2, 1) and out["reward"].dtype == torch.float32
    unshaped = CartPoleEnv(1, design=[2.0], shaped=False, seed=0)
    unshaped.reset()
    assert float(step(unshaped, [0])["reward"]) == 1.0


def test_truncation():
    env = CartPoleEnv(2, max_episode_steps=500, seed=0)
    env.reset()
    for t in range(500):
        env.state.zero_()  # keep the pole upright so nothing terminates
        out = step(env, [0, 1])
        assert not out["terminated"].any()
        assert bool(out["truncated"].all()) == (t == 499)
        assert torch.equal(out["done"], out["truncated"])
    td = env.reset()
    assert not td["done"].any() and (env.step_count == 0).all()


def test_partial_reset_leaves_others_untouched():
    env = CartPoleEnv(3, seed=0)
    td = env.reset()
    for _ in range(5):
        td["action"] = env.action_spec.rand()
        td = env.step(td)
        td = td["next"].clone()
    before = env.state.clone()
    counts = env.step_count.clone()
    td["_reset"] = torch.tensor([[False], [True], [False]])
    out = env.reset(td)
    assert torch.equal(env.state[[0, 2]], before[[0, 2]])
    assert not torch.equal(env.state[1], before[1])
    assert env.state[1].abs().max() <= 0.05
    assert env.step_count.tolist() == [counts[0].item(), 0, counts[2].item()]
    torch.testing.assert_close(out["observation"], env.state.float())


def test_specs_and_rollout():
    env = CartPoleEnv(4, seed=0)
    check_env_specs(env)
    td = env.rollout(20, break_when_any_done=False)
    assert td["next", "observation"].shape == (4, 20, 4)
    assert td["action"].dtype == torch.int64
    for key in ("done", "terminated", "truncated"):
        assert td["next", key].shape == (4, 20, 1) and td["next", key].dtype == torch.bool


def test_seeding():
    a = CartPoleEnv(3, seed=7).reset()["observation"]
    b = CartPoleEnv(3, seed=7).reset()["observation"]
    c = CartPoleEnv(3, seed=8).reset()["observation"]
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert a.abs().max() <= 0.05


def test_batch_of_designs_matches_single_envs():
    assert_batch_matches_singles(CartPoleEnv, [[0.3], [0.5], [2.5]], num_actions=2, steps=100, seed=3)


def test_design_changes_dynamics_and_validation():
    env = CartPoleEnv(2, seed=0)
    env.reset()
    env.state.copy_(torch.tensor([[0.0, 0.0, 0.1, 0.0]] * 2, dtype=torch.float64))
    env.set_design([2.0], env_ids=[1])
    assert env.design[:, 0].tolist() == [0.5, 2.0]
    out = step(env, [1, 1])
    # a longer pole has a smaller angular acceleration
    assert out["observation"][1, 3].abs() < out["observation"][0, 3].abs()
    assert torch.equal(out["observation"][:, 0], torch.zeros(2))
    with pytest.raises(ValueError, match="pole_length"):
        env.set_design([5.0])
    with pytest.raises(ValueError, match="expects 1"):
        env.set_design([0.5, 0.5])
    with pytest.raises(ValueError, match="out of range"):
        env.set_design([0.5], env_ids=[2])
    with pytest.raises(ValueError, match="num_envs=0 is invalid"):
        CartPoleEnv(0)


def test_partial_step():
    env = CartPoleEnv(2, seed=0)
    td = env.reset()
    before = env.state.clone()
    td["action"] = torch.tensor([1, 1])
    td["_step"] = torch.tensor([True, False])
    out = env._step(td)
    assert torch.equal(env.state[1], before[1]) and not torch.equal(env.state[0], before[0])
    assert env.step_count.tolist() == [1, 0]
    assert out["reward"][1, 0] == 0.0
    assert isinstance(out, TensorDict)
