"""Shared helpers for the env tests."""

import torch
from tensordict import TensorDict


def step(env, actions):
    """One raw step of a batched env with int actions ``[N]``; returns the next tensordict."""
    td = TensorDict({"action": torch.as_tensor(actions, dtype=torch.int64)}, batch_size=env.batch_size)
    return env.step(td)["next"]


def step_both(gym_env, env, action: int):
    """Steps a gymnasium env and sub-env 0 of ours with ``action``; asserts they agree; returns ours and terminated."""
    import numpy as np

    obs, reward, terminated, _, _ = gym_env.step(action)
    out = step(env, [action])
    np.testing.assert_allclose(out["observation"][0].numpy(), obs, atol=1e-5, rtol=0)
    assert out["observation"].dtype == torch.float32
    assert float(out["reward"][0, 0]) == reward
    assert bool(out["terminated"][0, 0]) == terminated
    return out, terminated


def assert_batch_matches_singles(env_cls, designs, num_actions, steps, seed, atol=0.0):
    """A batch of sub-envs with different designs behaves as one single env per design.

    Steps the batch and the singles from the same states with the same random actions,
    comparing observation, reward, terminated and truncated; when a sub-env terminates,
    every env is re-synced to the zero state so that the comparison goes on.
    """
    import numpy as np

    n = len(designs)
    batched = env_cls(n, design=designs, seed=0)
    singles = [env_cls(1, design=d, seed=0) for d in designs]
    batched.reset()
    for i, single in enumerate(singles):
        single.reset()
        single.state.copy_(batched.state[i : i + 1])
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        actions = rng.integers(num_actions, size=n)
        out = step(batched, actions)
        for i, single in enumerate(singles):
            one = step(single, actions[i : i + 1])
            for key in ("observation", "reward", "terminated", "truncated"):
                torch.testing.assert_close(out[key][i], one[key][0], atol=atol, rtol=0, msg=key)
        if out["terminated"].any():
            batched.state.zero_()
            for single in singles:
                single.state.zero_()
