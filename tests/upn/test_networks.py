import pytest
import torch
from torchrl.data import Bounded, Composite, Unbounded

from ecode.envs import make_env
from ecode.upn import make_upn


def _continuous_specs(obs_dim=5, design_dim=2, action_dim=3):
    obs = Composite(observation=Unbounded(shape=(4, obs_dim)), design=Bounded(-1, 1, shape=(4, design_dim)), shape=(4,))
    return obs, Bounded(-2.0, 2.0, shape=(4, action_dim))


def test_discrete_actor_and_critic_read_observation_and_design():
    env = make_env("cartpole", num_envs=4)
    actor, critic = make_upn(env.observation_spec, env.action_spec)
    td = critic(actor(env.reset()))
    assert td["action"].shape == (4,)
    assert env.action_spec.is_in(td["action"])
    assert td["action_log_prob"].shape == (4,)
    assert td["state_value"].shape == (4, 1)
    # The design is an input: changing it changes the value estimate.
    other = td.clone()
    other["design"] = -td["design"] + 0.5
    assert not torch.allclose(critic(other)["state_value"], td["state_value"])


def test_continuous_actor_samples_inside_the_action_box():
    obs_spec, action_spec = _continuous_specs()
    actor, critic = make_upn(obs_spec, action_spec, hidden_sizes=(32, 32))
    td = obs_spec.rand()
    out = critic(actor(td))
    assert out["action"].shape == (4, 3)
    assert (out["action"].abs() <= 2.0).all()
    assert out["state_value"].shape == (4, 1)
    linear = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)]
    assert [m.in_features for m in linear][0] == 7  # 5 observation + 2 design
    assert len(linear) == 3


def test_default_architecture_is_three_hidden_layers_of_64():
    env = make_env("acrobot", num_envs=2)
    actor, critic = make_upn(env.observation_spec, env.action_spec)
    for module, out in ((actor, 3), (critic, 1)):
        shapes = [(m.in_features, m.out_features) for m in module.modules() if isinstance(m, torch.nn.Linear)]
        assert shapes == [(6 + 4, 64), (64, 64), (64, 64), (64, out)]


def test_init_scale_sets_the_initial_action_noise():
    obs_spec, action_spec = _continuous_specs()
    td = obs_spec.rand()
    for init_scale in (1.0, 0.2):
        torch.manual_seed(0)
        actor, _ = make_upn(obs_spec, action_spec, init_scale=init_scale)
        scale = actor(td.clone())["scale"]
        # the output layer starts near zero, so the scale starts near init_scale
        assert torch.allclose(scale, torch.full_like(scale, init_scale), rtol=0.05)


def test_init_scale_must_be_positive():
    obs_spec, action_spec = _continuous_specs()
    with pytest.raises(ValueError, match=r"init_scale=0\.0 is invalid: must be > 0\.01"):
        make_upn(obs_spec, action_spec, init_scale=0.0)


def test_ppo_config_sets_every_network_keyword_of_make_upn():
    import inspect

    from ecode.upn import PPOConfig

    keywords = [p for p in inspect.signature(make_upn).parameters.values() if p.kind == p.KEYWORD_ONLY]
    own = {p.name for p in keywords} - {"activation", "in_keys"}  # fixed by the UPN's design, not settings
    assert set(PPOConfig().network_kwargs()) == own


def test_orthogonal_init_and_the_continuous_policy_forms():
    env = make_env("hopper", num_envs=3, nthread=1)
    plain, _ = make_upn(env.observation_spec, env.action_spec)
    ortho, _ = make_upn(env.observation_spec, env.action_spec, orthogonal_init=True)
    first = next(m for m in ortho.modules() if isinstance(m, torch.nn.Linear))
    w = first.weight.detach()
    # a tall [64, 13] matrix: its columns are orthogonal, of norm sqrt(2)
    torch.testing.assert_close(w.T @ w, 2.0 * torch.eye(w.shape[1]), atol=1e-4, rtol=0)
    v = next(m for m in plain.modules() if isinstance(m, torch.nn.Linear)).weight.detach()
    assert not torch.allclose(v.T @ v, 2.0 * torch.eye(v.shape[1]), atol=1e-2)  # torch's default init is not
    normal, _ = make_upn(
        env.observation_spec, env.action_spec, distribution="normal", independent_scale=True, init_scale=0.5
    )
    td = normal(env.reset())
    torch.testing.assert_close(td["scale"], torch.full_like(td["scale"], 0.5))
    with pytest.raises(ValueError, match="distribution='beta' is invalid: choose from tanh_normal, normal"):
        make_upn(env.observation_spec, env.action_spec, distribution="beta")
