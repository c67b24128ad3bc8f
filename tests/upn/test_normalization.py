import functools

import torch

from ecode.envs import make_env
from ecode.upn import PPOConfig, PPOTrainer
from ecode.upn.normalization import RunningNorm


def test_batches_merge_to_the_statistics_of_all_the_data():
    torch.manual_seed(0)
    data = torch.randn(1000, 3) * torch.tensor([1.0, 5.0, 0.1]) + torch.tensor([2.0, -3.0, 10.0])
    norm = RunningNorm(3)
    for chunk in data.split(137):
        norm.update(chunk)
    torch.testing.assert_close(norm.mean, data.mean(0))
    torch.testing.assert_close(norm.var, data.var(0, unbiased=False), rtol=1e-4, atol=1e-6)
    assert int(norm.count) == 1000
    out = norm(data)
    torch.testing.assert_close(out.mean(0), torch.zeros(3), atol=1e-4, rtol=0)
    assert norm(torch.full((1, 3), 1e6)).max() == norm.clip


def test_trainer_updates_and_saves_the_statistics_of_its_policy():
    cfg = PPOConfig(
        num_envs=2,
        frames_per_batch=64,
        min_steps_per_env=32,
        minibatch_size=32,
        epochs=1,
        normalize_observations=True,
        reward_scale=0.1,
    )
    trainer = PPOTrainer(functools.partial(make_env, "cartpole", shaped=False), cfg, policy_mode="per_design")
    result = trainer.train((1.0,), steps=128, key="a")
    norm = trainer.policy(key="a").obs_norm
    assert int(norm.count) == result.steps
    assert trainer.policy(key="b").obs_norm.count == 0  # per-design statistics
    state = trainer.state_dict()["policies"]["a"]["actor"]
    assert any(name.endswith("mean") for name in state)
    # Returns stay in the env's units whatever reward_scale PPO learns from.
    assert result.episodes > 0 and all(r == int(r) and r >= 8 for r in result.episode_returns)
