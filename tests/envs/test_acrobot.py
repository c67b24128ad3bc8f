import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from ecode.envs import AcrobotEnv

from ._helpers import assert_batch_matches_singles, step, step_both


def _gym(**constants):
    env = gym.make("Acrobot-v1").unwrapped
    env.reset(seed=0)
    for name, value in constants.items():
        setattr(env, name, value)  # instance attributes shadow the class constants
    return env


def _random_state(rng):
    return np.concatenate(
        [
            rng.uniform(-np.pi, np.pi, 2),
            rng.uniform(-4 * np.pi, 4 * np.pi, 1),
            rng.uniform(-9 * np.pi, 9 * np.pi, 1),
        ]
    )


def _one_step_parity(g, env, rng, n):
    for _ in range(n):
        s = _random_state(rng)
        a = int(rng.integers(3))
        g.state = s.copy()
        env.state[0] = torch.from_numpy(s)
        obs, reward, terminated, _, _ = g.step(a)
        out = step(env, [a])
        # float64 state: equal up to last-ulp differences between torch's and
        # libm's sin/cos
        np.testing.assert_allclose(env.state[0].numpy(), np.asarray(g.state), atol=1e-9, rtol=0)
        np.testing.assert_allclose(out["observation"][0].numpy(), obs, atol=1e-6, rtol=0)
        assert float(out["reward"][0, 0]) == reward
        assert bool(out["terminated"][0, 0]) == terminated


def test_one_step_parity_with_gymnasium():
    _one_step_parity(_gym(), AcrobotEnv(1, seed=0), np.random.default_rng(0), 300)


def test_trajectory_parity_with_gymnasium():
    g = _gym()
    env = AcrobotEnv(1, seed=0)
    rng = np.random.default_rng(1)

    def sync():
        s = rng.uniform(-0.1, 0.1, size=4)
        g.state = s.copy()
        env.state[0] = torch.from_numpy(s)

    sync()
    for _ in range(200):
        out, terminated = step_both(g, env, int(rng.integers(3)))
        if terminated:
            sync()


def test_design_maps_to_gymnasium_constants():
    # uniform rods: lc = l / 2, I = m * l**2; with I1 == I2 gymnasium can express it
    env = AcrobotEnv(1, design=[1.5, 1.5, 0.5, 0.5], seed=0)
    g = _gym(
        LINK_LENGTH_1=1.5,
        LINK_COM_POS_1=0.75,
        LINK_COM_POS_2=0.75,
        LINK_MASS_1=0.5,
        LINK_MASS_2=0.5,
        LINK_MOI=1.125,
    )
    _one_step_parity(g, env, np.random.default_rng(2), 200)


def test_design_changes_dynamics():
    env = AcrobotEnv(2, design=[[1.0, 1.0, 1.0, 1.0], [1.8, 0.4, 1.0, 2.0]], seed=0)
    env.reset()
    env.state.copy_(torch.tensor([[0.3, -0.2, 0.0, 0.0]] * 2, dtype=torch.float64))
    out = step(env, [2, 2])
    assert not torch.allclose(out["observation"][0], out["observation"][1])
    env.set_design([1.0, 1.0, 1.0, 1.0], env_ids=[1])
    env.state.copy_(torch.tensor([[0.3, -0.2, 0.0, 0.0]] * 2, dtype=torch.float64))
    out = step(env, [2, 2])
    assert torch.equal(out["observation"][0], out["observation"][1])
    with pytest.raises(ValueError, match="link_mass_2"):
        env.set_design([1.0, 1.0, 1.0, 2.5])


def test_reward_termination_truncation():
    env = AcrobotEnv(2, max_episode_steps=500, seed=0)
    env.reset()
    env.state.zero_()  # hanging at rest with zero torque stays at rest
    for t in range(500):
        out = step(env, [1, 1])
        assert (out["reward"] == -1.0).all() and not out["terminated"].any()
        assert bool(out["truncated"].all()) == (t == 499)
    env.reset()
    # sub-env 1 just below the goal, swinging up: terminal with reward 0
    env.state.copy_(torch.tensor([[0.0, 0.0, 0.0, 0.0], [np.pi, 0.0, 0.0, 0.0]], dtype=torch.float64))
    out = step(env, [1, 1])
    assert out["terminated"][:, 0].tolist() == [False, True]
    assert out["reward"][:, 0].tolist() == [-1.0, 0.0]
    assert out["done"][:, 0].tolist() == [False, True]


def test_wrapping_and_velocity_clip():
    env = AcrobotEnv(1, seed=0)
    env.reset()
    env.state[0] = torch.tensor([3.1, -3.1, 12.0, -28.0], dtype=torch.float64)
    for _ in range(20):
        step(env, [2])
        s = env.state[0]
        assert s[:2].abs().max() <= np.pi
        assert s[2].abs() <= 4 * np.pi and s[3].abs() <= 9 * np.pi


def test_partial_reset_and_seeding():
    env = AcrobotEnv(3, seed=0)
    td = env.reset()
    assert td["observation"].shape == (3, 6)
    for _ in range(3):
        td["action"] = env.action_spec.rand()
        td = env.step(td)["next"].clone()
    before = env.state.clone()
    td["_reset"] = torch.tensor([[True], [False], [False]])
    env.reset(td)
    assert torch.equal(env.state[1:], before[1:]) and not torch.equal(env.state[0], before[0])
    assert env.state[0].abs().max() <= 0.1
    assert env.step_count.tolist() == [0, 3, 3]
    a = AcrobotEnv(2, seed=5).reset()["observation"]
    assert torch.equal(a, AcrobotEnv(2, seed=5).reset()["observation"])


def test_specs():
    env = AcrobotEnv(4, seed=0)
    check_env_specs(env)
    assert env.action_spec.space.n == 3


def test_batch_of_designs_matches_single_envs():
    designs = [[1.0, 1.0, 1.0, 1.0], [0.5, 1.5, 0.3, 1.2], [2.0, 0.1, 2.0, 0.1]]
    assert_batch_matches_singles(AcrobotEnv, designs, num_actions=3, steps=60, seed=4, atol=1e-6)
