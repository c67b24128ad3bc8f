import copy
import functools
import math
import warnings

import pytest
import torch
from torchrl.envs import RewardSum, Transform

from ecode.envs import make_env
from ecode.envs.failure import DesignFailure
from ecode.upn import PPOConfig, PPOPolicy, PPOTrainer

TINY = dict(num_envs=4, frames_per_batch=128, min_steps_per_env=64, minibatch_size=64, epochs=2)


def trainer(mode="shared", env="cartpole", **overrides):
    return PPOTrainer(functools.partial(make_env, env), PPOConfig(**{**TINY, **overrides}), policy_mode=mode, seed=0)


def test_plan_spends_at_most_the_steps_and_nearly_all_of_them():
    t = trainer()
    for steps in (128, 200, 1000, 5035, 77_777):
        iterations, num_envs, rollout = t.plan(steps)
        used = iterations * num_envs * rollout
        assert used <= steps
        assert steps - used < iterations * num_envs
        assert 128 <= num_envs * rollout < 2 * 128 + num_envs
        # Each env runs at least min_steps_per_env steps, unless the trial is too short for even one env.
        assert 1 <= num_envs <= 4
        assert num_envs == 1 or iterations * rollout >= 64


def test_trial_smaller_than_one_batch_is_a_clear_error():
    with pytest.raises(ValueError, match="127 steps is too small.*frames_per_batch=128"):
        trainer().train((0.5,), steps=127)


def test_train_reports_steps_episodes_and_score():
    result = trainer().train((0.5,), steps=1000)
    assert result.steps <= 1000 and result.steps > 1000 - result.iterations * result.num_envs
    assert result.episodes > 0  # a random CartPole policy falls within ~20 steps
    assert 1 <= len(result.episode_returns) <= 10
    assert result.score == pytest.approx(sum(result.episode_returns) / len(result.episode_returns))


def test_shared_mode_keeps_one_policy_and_carries_it_over():
    t = trainer("shared")
    t.train((0.5,), steps=256)
    weights = [p.clone() for p in t.policy().actor.parameters()]
    t.train((2.0,), steps=256)
    assert len(t.state_dict()["policies"]) == 1
    assert any(not torch.equal(a, b) for a, b in zip(weights, t.policy().actor.parameters()))


def test_per_design_mode_keeps_an_independent_policy_per_design():
    t = trainer("per_design")
    t.train((0.5,), steps=256, key=0)
    first = [p.clone() for p in t.policy(key=0).actor.parameters()]
    t.train((2.0,), steps=256, key=1)
    assert set(t.state_dict()["policies"]) == {0, 1}
    assert all(torch.equal(a, b) for a, b in zip(first, t.policy(key=0).actor.parameters()))
    assert t.policy(key=0) is not t.policy(key=1)


def test_state_dict_round_trip_restores_policies_and_optimiser():
    t = trainer("per_design")
    t.train((0.5,), steps=256, key=3)
    fresh = trainer("per_design")
    fresh.load_state_dict(t.state_dict())
    for a, b in zip(t.policy(key=3).actor.parameters(), fresh.policy(key=3).actor.parameters()):
        assert torch.equal(a, b)
    assert (
        fresh.policy(key=3).optimizer.state_dict()["state"].keys()
        == t.policy(key=3).optimizer.state_dict()["state"].keys()
    )
    with pytest.raises(ValueError, match="policy_mode"):
        trainer("shared").load_state_dict(t.state_dict())


def test_evaluate_runs_one_deterministic_episode_per_env():
    t = trainer()
    returns = t.evaluate((0.5,), episodes=3)
    assert len(returns) == 3
    assert all(0 < r <= 500 for r in returns)


def test_eval_score_mode_counts_evaluation_steps_in_the_trial():
    t = trainer(score="eval", eval_episodes=2)
    assert t.min_trial_steps == 128 + 2 * 500
    result = t.train((0.5,), steps=2000)
    assert result.steps <= 2000
    assert len(result.episode_returns) == 2


def test_ppo_learns_cartpole():
    torch.manual_seed(0)
    t = PPOTrainer(
        functools.partial(make_env, "cartpole", shaped=False),
        PPOConfig(num_envs=8, frames_per_batch=1024, min_steps_per_env=500),
        seed=0,
    )
    first = t.train((0.5,), steps=2048).score
    for _ in range(5):
        last = t.train((0.5,), steps=8192).score
    assert first < 60
    assert last > 100  # seeds 0-3 reached 124-334 (random play: about 20)


def test_trainer_warns_when_torch_runs_more_than_one_thread():
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        with pytest.warns(UserWarning, match=r"torch uses 2 intra-op threads.*torch.set_num_threads\(1\)"):
            trainer()
    finally:
        torch.set_num_threads(threads)
    with warnings.catch_warnings(record=True) as caught:  # one thread (tests/conftest.py): no warning
        warnings.simplefilter("always")
        trainer()
    assert not [w for w in caught if "intra-op threads" in str(w.message)]


def test_bad_policy_mode_is_rejected():
    with pytest.raises(ValueError, match="policy_mode='both'.*shared, per_design"):
        trainer("both")


def test_train_many_gives_each_design_what_train_would_give_it():
    t = trainer("shared")
    designs = [(0.3,), (1.425,), (2.9,)]
    results = t.train_many(designs, steps=1000, keys=[0, 1, 2])
    iterations, num_envs, rollout = t.plan(1000)
    assert len(results) == 3
    for result in results:
        assert result.steps == iterations * num_envs * rollout
        assert result.num_envs == num_envs and result.iterations == iterations
        assert result.episodes > 0
    # Each group of sub-envs runs its own design: with the shaped reward a step is
    # worth exp(-((l - 1.425) / 1)**2), so a return divided by its length tells the design.
    env = make_env("cartpole", design=[[d[0]] for d in designs], num_envs=3)
    rewards = env.rollout(1)["next", "reward"].squeeze()
    per_step = torch.tensor([math.exp(-(((d[0] - 1.425) / 1.0) ** 2)) for d in designs])
    torch.testing.assert_close(rewards, per_step)
    assert results[1].score > results[0].score and results[1].score > results[2].score


def test_train_many_needs_the_shared_upn():
    with pytest.raises(ValueError, match="per_design.*one design at a time, got 2"):
        trainer("per_design").train_many([(0.5,), (1.0,)], steps=256)


class _ExplodeLongPoles(Transform):
    """Fault injection: from the 3rd step on, a sub-env whose pole is longer than 2.5 'explodes'."""

    def __init__(self):
        super().__init__()
        self.steps = 0

    def _step(self, tensordict, next_tensordict):
        self.steps += 1
        design = self.parent.base_env.design[:, 0]
        bad = (design > 2.5).nonzero().flatten()
        if self.steps >= 3 and len(bad):
            raise DesignFailure("cartpole", (float(design[bad[0]]),), "forced explosion", sub_env=int(bad[0]))
        return next_tensordict


def _exploding_cartpole(**kwargs):
    env = make_env("cartpole", **kwargs)
    env.append_transform(_ExplodeLongPoles())
    return env


def test_an_exploding_design_is_a_scored_failure_and_the_others_go_on():
    t = PPOTrainer(_exploding_cartpole, PPOConfig(**TINY), seed=0)
    lone = t.train((2.9,), steps=1000)
    assert lone.failed and lone.score == -math.inf and "forced explosion" in lone.error
    assert 0 < lone.steps <= 1000
    results = t.train_many([(0.5,), (2.9,), (1.4,)], steps=1000)
    assert [r.failed for r in results] == [False, True, False]
    assert results[1].score == -math.inf
    for r in (results[0], results[2]):
        assert math.isfinite(r.score) and r.episodes > 0
        assert 950 <= r.steps <= 1000  # the lost batch is counted, the rest of the trial is trained


def _uncompilable_long_poles(design=None, **kwargs):
    if design is not None and float(torch.as_tensor(design).max()) > 2.5:
        rows = torch.as_tensor(design).reshape(-1, 1)[:, 0]
        bad = int((rows > 2.5).nonzero()[0])
        raise DesignFailure("cartpole", (float(rows[bad]),), "the model does not compile", sub_env=bad)
    return make_env("cartpole", design=design, **kwargs)


def test_a_design_that_does_not_compile_is_a_scored_failure():
    t = PPOTrainer(_uncompilable_long_poles, PPOConfig(**TINY), seed=0)
    results = t.train_many([(0.5,), (2.9,)], steps=600)
    assert [r.failed for r in results] == [False, True]
    assert results[1].steps == 0 and "does not compile" in results[1].error
    assert results[0].steps > 0.9 * 600 and math.isfinite(results[0].score)


def test_evaluate_with_earlier_weights_then_gives_the_policy_its_own_back():
    t = trainer()
    t.train((0.5,), steps=1000)
    earlier = t.weights((0.5,))
    t.train((0.5,), steps=2000)
    now = t.weights((0.5,))
    with_earlier = t.evaluate((0.5,), episodes=3, weights=earlier)
    for part in ("actor", "critic"):  # restored
        assert all(torch.equal(now[part][k], v) for k, v in t.weights((0.5,))[part].items())
    other = trainer()
    other.policy((0.5,)).actor.load_state_dict(earlier["actor"])
    other.policy((0.5,)).critic.load_state_dict(earlier["critic"])
    other.trials_run = t.trials_run - 1  # the same evaluation env seed
    assert with_earlier == other.evaluate((0.5,), episodes=3)


def test_evaluate_with_same_starts_replays_the_previous_evaluations_start_states():
    t = trainer()
    t.train((0.5,), steps=1000)
    earlier = t.weights((0.5,))
    t.train((0.5,), steps=2000)
    first = t.evaluate((0.5,), episodes=4)
    assert t.evaluate((0.5,), episodes=4, same_starts=True) == first
    with_earlier = t.evaluate((0.5,), episodes=4, weights=earlier, same_starts=True)
    other = trainer()
    other.policy((0.5,)).actor.load_state_dict(earlier["actor"])
    other.policy((0.5,)).critic.load_state_dict(earlier["critic"])
    other.trials_run = t.trials_run - 1  # the seed of t's first evaluation above
    assert with_earlier == other.evaluate((0.5,), episodes=4)


def test_compiled_minibatch_steps_learn_what_eager_ones_do():
    """ppo.compile=true: the same update through torch.compile, equal up to float rounding."""
    eager, compiled = trainer(), trainer(compile=True)
    policy_e, policy_c = eager.policy(), compiled.policy()
    policy_c.load_state_dict(policy_e.state_dict())
    env = eager.make_env((1.0,), 4)
    with torch.no_grad():
        data = env.rollout(64, policy_e.actor, break_when_any_done=False)
    before = copy.deepcopy(policy_e.actor.state_dict())
    for _ in range(2):  # the second update runs the compiled graph again, with Adam's state
        torch.manual_seed(0)
        losses_e, _ = policy_e.update(data.clone())
        torch.manual_seed(0)
        losses_c, _ = policy_c.update(data.clone())
    assert losses_e.keys() == losses_c.keys()
    for k in losses_e:
        assert losses_c[k] == pytest.approx(losses_e[k], rel=1e-3, abs=1e-5), k
    after_e, after_c = policy_e.actor.state_dict(), policy_c.actor.state_dict()
    assert any(not torch.equal(after_e[k], before[k]) for k in before)  # it did train
    for k in after_e:
        torch.testing.assert_close(after_c[k], after_e[k], atol=1e-5, rtol=1e-4)
    with pytest.raises(ValueError, match="ppo.compile='yes' is invalid"):
        PPOConfig(compile="yes")
    # "auto" compiles the shared UPN's step only (a per-design policy would compile anew for each design)
    assert trainer(compile="auto").policy().compiled
    assert not trainer("per_design", compile="auto").policy((1.0,)).compiled


def rollout(t, steps=64):
    policy = t.policy()
    env = t.make_env((1.0,), 4)
    with torch.no_grad():
        return policy, env.rollout(steps, policy.actor, break_when_any_done=False)


def test_an_overflowing_probability_ratio_is_capped_not_nan():
    t = trainer()
    policy, data = rollout(t)
    data["action_log_prob"][0, 0] = -1e4  # a saturated action's log-prob: its ratio overflows to inf uncapped
    before = copy.deepcopy(policy.actor.state_dict())
    losses, skipped = policy.update(data)
    assert skipped == 0 and math.isfinite(losses["loss_objective"])
    after = policy.actor.state_dict()
    assert any(not torch.equal(after[k], before[k]) for k in before)


def test_a_minibatch_step_whose_gradient_is_not_finite_is_skipped():
    t = trainer()
    policy, data = rollout(t)
    data["next", "reward"][0, -1] = float("nan")  # GAE carries it back through sub-env 0's 64 samples
    before = copy.deepcopy(policy.actor.state_dict())
    _, skipped = policy.update(data)
    assert skipped == 8  # 2 epochs of 4 minibatches of 64, each holding some of those samples
    after = policy.actor.state_dict()
    assert all(torch.equal(after[k], before[k]) for k in before)


def test_an_update_that_diverges_stops_with_a_clear_error():
    t = trainer()
    policy, data = rollout(t)
    with torch.no_grad():
        next(policy.critic.parameters()).fill_(float("nan"))  # a diverged critic
    with pytest.raises(
        FloatingPointError, match=r"PPO diverged: the policy's weights are no longer finite.* lower ppo.lr"
    ):
        policy.update(data)


def test_each_epoch_draws_its_shuffle_after_the_last_epochs_steps(monkeypatch):
    # The order runs made before ppo.overlap depend on: the first compiled step draws from the generator too.
    t = trainer(epochs=3)
    policy = t.policy((0.5,))
    events = []
    step, randperm = policy.step, torch.randperm
    policy.step = lambda minibatch: events.append("step") or step(minibatch)
    monkeypatch.setattr(torch, "randperm", lambda *a, **k: events.append("shuffle") or randperm(*a, **k))
    t.train((0.5,), steps=128)
    assert events == ["shuffle", "step", "step"] * 3  # 128 frames in 64-frame minibatches, 3 epochs


def test_init_scale_reaches_the_policy_and_bad_values_are_rejected():
    t = trainer(env="hopper", init_scale=0.25, normalize_observations=True)
    env = t.make_env((1.0, 1.0), 2)
    with torch.no_grad():
        scale = t.policy().actor(env.reset())["scale"]
    env.close()
    assert torch.allclose(scale, torch.full_like(scale, 0.25), rtol=0.05)
    with pytest.raises(ValueError, match=r"ppo.init_scale=0.01 is invalid: must be > 0.01"):
        PPOConfig(init_scale=0.01)


def test_stagger_cuts_the_last_sub_envs_first_episodes_and_scores_without_them(monkeypatch):
    torch.manual_seed(0)  # the cuts come from torch's generator: the same ones whichever tests ran before
    seen, drawn = [], []
    update, first_cuts = PPOPolicy.update, PPOTrainer.first_cuts
    monkeypatch.setattr(
        PPOPolicy, "update", lambda self, data, shuffles=None: seen.append(data.clone()) or update(self, data, shuffles)
    )
    monkeypatch.setattr(PPOTrainer, "first_cuts", lambda self, k, n: drawn.append(first_cuts(self, k, n)) or drawn[-1])
    env_fn = functools.partial(make_env, "cartpole", max_episode_steps=25)
    result = PPOTrainer(env_fn, PPOConfig(**{**TINY, "stagger": 0.5}), seed=0).train((0.5,), steps=512)
    cuts = drawn[0].tolist()
    assert cuts[:2] == [0, 0] and all(1 <= c < 25 for c in cuts[2:])  # the last half, at ages under the limit
    data = torch.cat(seen, dim=1)
    done, truncated = data["next", "done"][..., 0], data["next", "truncated"][..., 0]
    first_ends = [int(done[e].nonzero()[0]) + 1 for e in range(4)]  # steps the first episode lasted
    was_cut = [c > 0 and end == c and bool(truncated[e, end - 1]) for e, (c, end) in enumerate(zip(cuts, first_ends))]
    assert all(end <= c for c, end in zip(cuts[2:], first_ends[2:]))  # ended by its cut at the latest
    assert sum(was_cut) >= 1 and not any(was_cut[:2])
    assert result.episodes == int(done.sum()) - sum(was_cut)  # the cut episodes are not counted, nor scored


def test_stagger_must_be_a_fraction_and_needs_the_fast_collector():
    for bad in (1.5, -0.1, True, "half"):
        with pytest.raises(ValueError, match=f"ppo.stagger={bad!r} is invalid: must be a fraction of sub-envs"):
            PPOConfig(stagger=bad)
    with pytest.raises(
        ValueError,
        match="ppo.stagger=0.5 cuts episodes in ecode's FastCollector: it needs "
        "ppo.collector=fast or auto, got torchrl",
    ):
        PPOConfig(stagger=0.5, collector="torchrl")


def test_stagger_on_an_env_the_fast_collector_cannot_drive_names_the_fix():
    def with_reward_sum(**kwargs):
        env = make_env("cartpole", **kwargs)
        env.append_transform(RewardSum())
        return env

    t = PPOTrainer(with_reward_sum, PPOConfig(**{**TINY, "stagger": 0.5}), seed=0)
    with pytest.raises(
        ValueError,
        match="ppo.stagger=0.5 needs ecode's FastCollector, which cannot drive this env "
        r"\(see .*\): set ppo.stagger=0",
    ):
        t.train((0.5,), steps=512)


def test_train_started_scores_other_episodes_only_when_some_had_room_to_finish():
    # 4 envs x 250 steps: no episode has room for CartPole's 500-step limit, so both modes score alike
    scores = []
    for score in ("train", "train_started"):
        torch.manual_seed(0)
        scores.append(trainer(score=score).train((0.5,), steps=1000).score)
    assert scores[0] == scores[1]
    # 4 envs x 700 steps: the episodes that started by step 200 are scored, not the last ones to end
    results = []
    for score in ("train", "train_started"):
        torch.manual_seed(0)
        results.append(trainer(score=score, min_steps_per_env=600).train((0.5,), steps=4 * 700))
    assert results[0].episodes == results[1].episodes  # the same training
    assert results[1].episode_returns != results[0].episode_returns
    assert results[1].score == pytest.approx(sum(results[1].episode_returns) / len(results[1].episode_returns))


def test_bad_score_mode_names_the_choices():
    with pytest.raises(ValueError, match="ppo.score='last' is invalid: choose from train, train_started, eval"):
        PPOConfig(score="last")
