"""Checkpoints inside a trial group: a group resumed from any of its progress snapshots ends as if never stopped."""

import functools
import io

import pytest
import torch

from ecode.envs import make_env
from ecode.upn import PPOConfig, PPOTrainer

TINY = dict(num_envs=4, frames_per_batch=128, min_steps_per_env=64, minibatch_size=64, epochs=2)
STEPS = 6 * 128  # six PPO iterations per design
CASES = {
    "cartpole": ("cartpole", {}, [(0.5,), (1.5,)]),
    "cartpole-stagger": ("cartpole", {"stagger": 0.5}, [(0.5,), (1.5,)]),
    "hopper": ("hopper", {}, [(1.0, 1.0), (1.5, 0.8)]),
    "hopper-overlap": ("hopper", {"overlap": True}, [(1.2, 0.9)]),
    "hopper-overlap-refresh": ("hopper", {"overlap": True, "overlap_refresh": True}, [(1.2, 0.9)]),
}
VOLATILE = ("wall_time_s", "update_time_s")


def trainer(env: str, mode: str = "shared", **overrides) -> PPOTrainer:
    env_fn = functools.partial(make_env, env, **({"nthread": 1} if env != "cartpole" else {}))
    return PPOTrainer(env_fn, PPOConfig(**{**TINY, **overrides}), policy_mode=mode, seed=0)


def through_a_file(progress: dict) -> dict:
    """``progress`` as a checkpoint holds it: saved by torch and loaded back with ``weights_only``."""
    buffer = io.BytesIO()
    torch.save(progress, buffer)
    buffer.seek(0)
    return torch.load(buffer, weights_only=True)


def outcome(t: PPOTrainer, designs, keys=None) -> tuple[list[dict], dict]:
    torch.manual_seed(1)  # actions are drawn from torch's generator, which a resumed group restores
    results = t.train_many(designs, STEPS, keys)
    t.close()
    return [{k: v for k, v in r.to_dict().items() if k not in VOLATILE} for r in results], t.weights(designs[0])


def assert_same_weights(a: dict, b: dict) -> None:
    for part in ("actor", "critic"):
        for name, value in a[part].items():
            assert torch.equal(value, b[part][name]), f"{part}.{name} differs"


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_group_resumed_from_a_snapshot_ends_as_the_uninterrupted_one(case):
    env, overrides, designs = CASES[case]
    expected, weights = outcome(trainer(env, **overrides), designs)

    snapshots = []
    watched = trainer(env, **overrides)
    watched.checkpoint_interval_s = 0.0  # after every PPO iteration but the last
    watched.on_checkpoint = lambda progress: snapshots.append(through_a_file(progress))
    got, got_weights = outcome(watched, designs)
    assert got == expected  # taking snapshots changes nothing
    assert [s["log"]["batches"] for s in snapshots] == [1, 2, 3, 4, 5]

    resumed = trainer(env, **overrides)
    resumed.resume_group(snapshots[2])  # after the third of six batches
    got, got_weights = outcome(resumed, designs)
    assert got == expected
    assert_same_weights(got_weights, weights)


def test_per_design_policies_resume_too():
    designs, keys = [(1.2, 0.9)], ["config-3"]
    expected, weights = outcome(trainer("hopper", "per_design"), designs, keys)
    snapshots = []
    watched = trainer("hopper", "per_design")
    watched.checkpoint_interval_s = 0.0
    watched.on_checkpoint = lambda progress: snapshots.append(through_a_file(progress))
    outcome(watched, designs, keys)
    resumed = trainer("hopper", "per_design")
    resumed.resume_group(snapshots[2])
    got, got_weights = outcome(resumed, designs, keys)
    assert got == expected
    assert_same_weights(got_weights, weights)


def test_no_snapshot_is_taken_before_the_interval_has_passed():
    snapshots = []
    t = trainer("cartpole")
    t.checkpoint_interval_s = 3600.0
    t.on_checkpoint = snapshots.append
    outcome(t, [(0.5,)])
    assert snapshots == []


def test_a_snapshot_of_another_group_is_refused():
    snapshots = []
    t = trainer("cartpole")
    t.checkpoint_interval_s = 0.0
    t.on_checkpoint = snapshots.append
    outcome(t, [(0.5,)])
    other = trainer("cartpole")
    other.resume_group(snapshots[0])
    with pytest.raises(ValueError, match="not the one the run asks for"):
        other.train_many([(1.0,)], STEPS)
