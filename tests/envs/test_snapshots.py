"""Env snapshots: an env restored from another's snapshot steps on exactly as the other does."""

import pytest
import torch

from ecode.envs import get_design_space, make_env
from ecode.envs.mujoco import BUNDLED_ROBOTS

CASES = [("cartpole", {}), ("acrobot", {})] + [
    (robot, {"backend": backend}) for robot in sorted(BUNDLED_ROBOTS) for backend in ("batched", "gymnasium")
]


def play(env, td, steps: int, seed: int) -> tuple[list, object]:
    """``steps`` random steps from ``td``, sub-envs reset as their episodes end; the steps' outputs and the
    carried tensordict."""
    torch.manual_seed(seed)
    outputs = []
    for _ in range(steps):
        td = env.rand_action(td)
        td, td_next = env.step_and_maybe_reset(td)
        outputs.append(td["next"].exclude("design").clone())
        td = td_next
    return outputs, td


def a_design(name: str):
    """A design off the default, so that a restore into the default design would show."""
    space = get_design_space(name)
    return [lo + 0.3 * (hi - lo) for lo, hi in zip(space.low, space.high)]


@pytest.mark.parametrize(("name", "kwargs"), CASES, ids=[f"{n}-{k.get('backend', 'torch')}" for n, k in CASES])
def test_restored_env_steps_on_exactly(name, kwargs):
    design = a_design(name)
    env = make_env(name, design=design, num_envs=3, seed=0, max_episode_steps=30, **kwargs)
    _, td = play(env, env.reset(), 40, seed=1)  # past the first episodes' ends and resets
    snapshot = env.base_env.snapshot()
    carried = td.clone()
    expected, _ = play(env, td, 50, seed=2)

    other = make_env(name, design=design, num_envs=3, seed=123, max_episode_steps=30, **kwargs)
    other.reset()
    other.base_env.restore(snapshot)
    got, _ = play(other, carried, 50, seed=2)
    assert any(out["done"].any() for out in expected)  # the comparison covers resets after the restore
    for t, (a, b) in enumerate(zip(expected, got, strict=True)):
        for key in a.keys(True, True):
            assert torch.equal(a[key], b[key]), f"step {t}: {key} differs"
    env.close()
    other.close()


@pytest.mark.parametrize("name", ["cartpole", "hopper"])
def test_restore_refuses_other_designs(name):
    env = make_env(name, num_envs=2, seed=0)
    env.reset()
    other = make_env(name, design=a_design(name), num_envs=2, seed=0)
    with pytest.raises(ValueError, match="other designs"):
        other.base_env.restore(env.base_env.snapshot())
