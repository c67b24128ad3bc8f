"""Shared helpers for the env tests."""

import torch
from tensordict import TensorDict


def step(env, actions):
    """One raw step of a batched env with int actions ``[N]``; returns the next tensordict."""
    td = TensorDict({"action": torch.as_tensor(actions, dtype=torch.int64)}, batch_size=env.batch_size)
    return env.step(td)["next"]
