"""The fast collector gives the Collector path's batches, bit for bit."""

import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs import RewardScaling, RewardSum

from ecode.envs import make_env
from ecode.upn import make_upn
from ecode.upn.collector import FastCollector, check_fast_collectable
from ecode.upn.networks import UPNSampler

KEYS = [
    "observation",
    "design",
    "action",
    "action_log_prob",
    ("next", "observation"),
    ("next", "design"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
    ("next", "truncated"),
    ("next", "episode_reward"),
]


def _batches(name, fast, reward_scale, num_envs=4, rollout_length=40, iterations=3, **env_kwargs):
    env = make_env(name, num_envs=num_envs, seed=3, max_episode_steps=25, **env_kwargs)
    torch.manual_seed(0)
    actor, _ = make_upn(env.observation_spec, env.action_spec, normalize_observations=True)
    torch.manual_seed(1)
    if fast:
        collector = FastCollector(
            env, actor, rollout_length=rollout_length, iterations=iterations, reward_scale=reward_scale
        )
    else:
        env.append_transform(RewardSum())
        env.append_transform(RewardScaling(loc=0.0, scale=reward_scale))
        frames = num_envs * rollout_length
        collector = Collector(
            env,
            actor,
            frames_per_batch=frames,
            total_frames=iterations * frames,
            auto_register_policy_transforms=False,
            trust_policy=True,
            track_traj_ids=False,
        )
    return [batch.select(*KEYS).clone() for batch in collector]


@pytest.mark.parametrize(
    "name,kwargs",
    [
        ("cartpole", {}),
        ("acrobot", {}),
        ("hopper", {"backend": "batched"}),
        ("hopper", {"backend": "gymnasium"}),
    ],
)
def test_fast_batches_equal_collector_batches(name, kwargs):
    fast = _batches(name, True, 0.1, **kwargs)
    reference = _batches(name, False, 0.1, **kwargs)
    assert len(fast) == len(reference) == 3
    for a, b in zip(fast, reference):
        assert a.shape == b.shape
        assert b["next", "done"].any()  # episodes ended and were reset inside the batches
        for key in KEYS:
            assert a[key].dtype == b[key].dtype, key
            # The actor's own TanhNormal log-prob rounds differently from a fresh
            # distribution's (the loss's, see the next test) in the last float32 bits.
            tol = 1e-4 if key == "action_log_prob" and name != "cartpole" and name != "acrobot" else 0
            torch.testing.assert_close(a[key], b[key], rtol=0, atol=tol, msg=f"{key} differs")


@pytest.mark.parametrize("name", ["walker2d", "cartpole"])
def test_sampler_log_prob_is_the_losss_log_prob(name):
    """What PPO's loss recomputes for the collected action at its first epoch: exactly the same."""
    env = make_env(name, num_envs=64, seed=0)
    actor, _ = make_upn(env.observation_spec, env.action_spec, normalize_observations=True)
    td = env.reset()
    action, log_prob = UPNSampler(actor)(td["observation"], td["design"])
    td["action"] = action
    assert torch.equal(actor.get_dist(td).log_prob(action), log_prob)


def test_fast_collector_rejects_unsupported_envs():
    env = make_env("cartpole", num_envs=2)
    env.append_transform(RewardSum())
    with pytest.raises(ValueError, match="ppo.collector=torchrl"):
        check_fast_collectable(env)
    with pytest.raises(ValueError, match="ppo.collector=torchrl"):
        check_fast_collectable(env.base_env)
    actor = torch.nn.Linear(2, 2)
    with pytest.raises(ValueError, match="make_upn"):
        UPNSampler(actor)


def _cut_batches(first_cut, num_envs=4):
    env = make_env("cartpole", num_envs=num_envs, seed=3, max_episode_steps=25)
    torch.manual_seed(0)
    actor, _ = make_upn(env.observation_spec, env.action_spec)
    torch.manual_seed(1)
    batches = FastCollector(env, actor, rollout_length=10, iterations=3, first_cut=first_cut)
    return torch.cat([b.select(*KEYS) for b in batches], dim=1)  # [env, 30 steps]


def test_first_cut_truncates_only_the_first_episode_of_the_sub_envs_it_names():
    data = _cut_batches(torch.tensor([0, 3, 5, 0]))
    done, truncated, terminated = (data["next", key][..., 0] for key in ("done", "truncated", "terminated"))
    for env, cut in ((1, 3), (2, 5)):
        first_end = int(done[env].nonzero()[0])
        assert first_end == cut - 1 and truncated[env, first_end] and not terminated[env, first_end]
        # reset there: the next step starts a new episode, which runs to its own end
        assert data["next", "episode_reward"][env, cut, 0] == data["next", "reward"][env, cut, 0]
        later = done[env, cut:].nonzero().flatten() + cut
        assert all(terminated[env, t] or t - first_end == 25 for t in later.tolist()[:1])
    # no cut (0) or no first_cut at all: the same batches
    plain = _cut_batches(None)
    assert all(
        torch.equal(a, b)
        for a, b in zip(_cut_batches(torch.zeros(4, dtype=torch.long)).values(True, True), plain.values(True, True))
    )


def test_first_cut_needs_one_count_per_sub_env():
    env = make_env("cartpole", num_envs=4)
    actor, _ = make_upn(env.observation_spec, env.action_spec)
    with pytest.raises(ValueError, match=r"first_cut has shape \[3\]: it needs one step count per sub-env, \[4\]"):
        FastCollector(env, actor, rollout_length=8, iterations=1, first_cut=torch.tensor([1, 2, 3]))
