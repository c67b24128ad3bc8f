"""ppo.overlap: collection in a second process, one update behind the learner (or, with ppo.overlap_refresh,
refreshed epoch by epoch)."""

import copy
import functools
import math

import pytest
import torch
from torchrl.envs import StepCounter

from ecode.config import check_overrides
from ecode.envs import make_env
from ecode.envs.failure import DesignFailure
from ecode.upn import PPOConfig, PPOPolicy, PPOTrainer, make_upn
from ecode.upn.overlap import CollectorProcess, flat_parameters, load_flat_parameters
from ecode.upn.sources import refresh_schedule

TINY = dict(num_envs=4, frames_per_batch=128, min_steps_per_env=64, minibatch_size=64, epochs=2)
CARTPOLE = functools.partial(make_env, "cartpole")


def overlapped(env_fn=CARTPOLE, mode="shared", **overrides):
    return PPOTrainer(env_fn, PPOConfig(**{**TINY, "overlap": True, **overrides}), policy_mode=mode, seed=0)


def exploding_cartpole(design=None, **kwargs):
    """CartPole whose sub-envs with a pole longer than 2.5 'explode' from their 3rd step on (built in the worker)."""
    env = make_env("cartpole", design=design, **kwargs)
    base, step, calls = env.base_env, env.base_env._step, [0]

    def exploding(tensordict):
        calls[0] += 1
        poles = base.design[:, 0]
        bad = (poles > 2.5).nonzero().flatten()
        if calls[0] >= 3 and len(bad):
            raise DesignFailure("cartpole", (float(poles[bad[0]]),), "forced explosion", sub_env=int(bad[0]))
        return step(tensordict)

    base._step = exploding
    return env


def uncompilable_long_poles(design=None, **kwargs):
    rows = torch.as_tensor(design if design is not None else [0.5]).reshape(-1, 1)[:, 0]
    if float(rows.max()) > 2.5:
        bad = int((rows > 2.5).nonzero()[0])
        raise DesignFailure("cartpole", (float(rows[bad]),), "the model does not compile", sub_env=bad)
    return make_env("cartpole", design=design, **kwargs)


def log_prob_under(actor, weights, data):
    """The log-probability of ``data``'s actions under ``actor`` with ``weights`` loaded."""
    actor.load_state_dict(weights)
    with torch.no_grad():
        return actor.get_dist(data).log_prob(data["action"])


def test_each_batch_is_collected_by_the_weights_from_before_the_last_update(monkeypatch):
    seen = []  # (the actor's weights as the update starts, the batch)
    update = PPOPolicy.update

    def recording(self, data, *args, **kwargs):
        seen.append((copy.deepcopy(self.actor.state_dict()), data.clone()))
        return update(self, data, *args, **kwargs)

    monkeypatch.setattr(PPOPolicy, "update", recording)
    t = overlapped()
    t.train((0.5,), steps=512)
    t.close()
    assert len(seen) == 4
    log_prob = functools.partial(log_prob_under, copy.deepcopy(t.policy((0.5,)).actor))

    for j, (own, data) in enumerate(seen):
        collector = seen[max(j - 1, 0)][0]  # batch 0 and 1: the trial's first weights; then one update behind
        torch.testing.assert_close(log_prob(collector, data), data["action_log_prob"])
        if j >= 1:  # sequential PPO would have collected it with these
            assert not torch.allclose(log_prob(own, data), data["action_log_prob"])


@pytest.mark.parametrize(
    ("setting", "other"),
    [
        ({"overlap": True}, {"overlap": False}),  # against sequential PPO
        ({"overlap": True, "overlap_refresh": True}, {"overlap": True}),  # against one update stale
    ],
)
def test_overlapped_runs_repeat_exactly_and_differ_from_others(setting, other):
    results = []
    for overrides in (setting, setting, other):
        t = PPOTrainer(CARTPOLE, PPOConfig(**TINY, **overrides), seed=0)
        torch.manual_seed(0)
        scores = [t.train((0.5,), steps=512).score, t.train((1.5,), steps=384).score]
        results.append((scores, t.weights()["actor"]))
        t.close()
    (first, w1), (again, w2), (_, w3) = results
    assert first == again
    assert all(torch.equal(w1[k], w2[k]) for k in w1)
    assert not all(torch.equal(w1[k], w3[k]) for k in w1)


def test_per_design_policies_overlap_too():
    t = overlapped(mode="per_design")
    a, b = t.train((0.5,), steps=512), t.train((1.5,), steps=512)
    t.close()
    assert a.steps == b.steps == 512 and math.isfinite(a.score) and math.isfinite(b.score)
    assert len(t.policies) == 2


def test_an_exploding_design_in_the_collector_process_is_a_scored_failure():
    t = overlapped(exploding_cartpole)
    lone = t.train((2.9,), steps=1000)
    assert lone.failed and lone.score == -math.inf and "forced explosion" in lone.error
    results = t.train_many([(0.5,), (2.9,), (1.4,)], steps=1000)
    t.close()
    assert [r.failed for r in results] == [False, True, False]
    assert all(math.isfinite(r.score) and 950 <= r.steps <= 1000 for r in (results[0], results[2]))


def test_a_design_the_collector_process_cannot_build_is_a_scored_failure():
    t = overlapped(uncompilable_long_poles)
    results = t.train_many([(0.5,), (2.9,)], steps=600)
    t.close()
    assert [r.failed for r in results] == [False, True]
    assert results[1].steps == 0 and "does not compile" in results[1].error
    assert math.isfinite(results[0].score)


def test_an_env_factory_that_does_not_pickle_is_a_clear_error():
    t = overlapped(lambda **kwargs: make_env("cartpole", **kwargs))
    with pytest.raises(ValueError, match="ppo.overlap=true .* must pickle"):
        t.train((0.5,), steps=256)
    t.close()


def cartpole_with_step_counter(**kwargs):
    """CartPole with a transform besides DesignConditioning (one the fast collector cannot drive)."""
    env = make_env("cartpole", **kwargs)
    env.append_transform(StepCounter())
    return env


def test_an_env_the_fast_collector_cannot_drive_names_the_overlap_setting():
    t = overlapped(cartpole_with_step_counter)
    with pytest.raises(ValueError, match=r"ppo.overlap=true needs .* StepCounter: set ppo.overlap=false"):
        t.train((0.5,), steps=256)
    t.close()


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        (["ppo.overlap=maybe"], "ppo.overlap=maybe is invalid: .* not a valid bool"),
        (["ppo.overlap_refresh=sometimes"], "ppo.overlap_refresh=sometimes is invalid: .* not a valid bool"),
    ],
)
def test_overlap_settings_of_the_wrong_type_name_their_key(overrides, match):
    with pytest.raises(ValueError, match=match):
        check_overrides(["env=hopper", *overrides])


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"overlap_refresh": True}, "ppo.overlap_refresh=true .* needs ppo.overlap=true"),
        ({"overlap": True, "collector": "torchrl"}, "ppo.overlap=true .* got torchrl"),
    ],
)
def test_bad_overlap_settings_are_rejected(overrides, match):
    with pytest.raises(ValueError, match=match):
        PPOConfig(**overrides)


def test_close_stops_the_collector_process():
    worker = CollectorProcess()
    process = worker._process
    worker.close()
    assert process.poll() is not None
    with pytest.raises(RuntimeError, match="no request is pending"):
        worker.result()


def test_close_kills_a_worker_that_does_not_stop(monkeypatch):
    import signal

    from ecode.upn import overlap

    monkeypatch.setattr(overlap, "STOP_TIMEOUT_S", 0.2)
    worker = CollectorProcess()
    process = worker._process
    process.send_signal(signal.SIGSTOP)  # it cannot read the stop request
    worker.close()
    assert process.poll() is not None


def test_overlap_passes_stagger_cuts_to_the_collector_process(monkeypatch):
    seen = []
    update = PPOPolicy.update
    monkeypatch.setattr(
        PPOPolicy,
        "update",
        lambda self, data, *args, **kwargs: seen.append(data.clone()) or update(self, data, *args, **kwargs),
    )
    t = overlapped(functools.partial(make_env, "cartpole", max_episode_steps=25), stagger=1.0)
    result = t.train((0.5,), steps=512)
    t.close()
    data = torch.cat(seen, dim=1)
    done, terminated = data["next", "done"][..., 0], data["next", "terminated"][..., 0]
    first_ends = [int(done[e].nonzero()[0]) for e in range(4)]
    cuts = sum(not terminated[e, end] and end + 1 < 25 for e, end in enumerate(first_ends))
    assert cuts >= 1 and result.episodes == int(done.sum()) - cuts


def test_refresh_steps_spread_the_epochs_over_the_rollout():
    assert refresh_schedule(4, 32) == {1: 8, 2: 16, 3: 24}
    assert refresh_schedule(4, 30) == {1: 8, 2: 15, 3: 23}  # ceil(e * T / E)
    assert refresh_schedule(4, 2) == {1: 1, 2: 1}  # epoch 3's step would be past the rollout: not sent


@pytest.mark.parametrize("normalize", [False, True])  # the refreshes send parameters only, never the statistics
def test_with_refresh_each_step_is_collected_by_the_weights_its_schedule_names(monkeypatch, normalize):
    seen = []  # (the actor's weights after each epoch of the update, from before it on; the batch)
    update = PPOPolicy.update

    def recording(self, data, shuffles=None, after_epoch=None):
        weights = [copy.deepcopy(self.actor.state_dict())]

        def snapshot(epoch):
            weights.append(copy.deepcopy(self.actor.state_dict()))
            if after_epoch is not None:
                after_epoch(epoch)

        out = update(self, data, shuffles, after_epoch=snapshot)
        seen.append((weights, data.clone()))
        return out

    monkeypatch.setattr(PPOPolicy, "update", recording)
    # 4 sub-envs x 32 steps: epochs 1-3 due at steps 8, 16, 24
    t = overlapped(epochs=4, overlap_refresh=True, normalize_observations=normalize)
    t.train((0.5,), steps=512)
    t.close()
    assert len(seen) == 4
    log_prob = functools.partial(log_prob_under, copy.deepcopy(t.policy((0.5,)).actor))

    assert seen[0][1].shape == (4, 32)
    torch.testing.assert_close(log_prob(seen[0][0][0], seen[0][1]), seen[0][1]["action_log_prob"])  # no update ran
    for j in range(1, 4):
        weights, data = seen[j - 1][0], seen[j][1]  # batch j was collected during update j-1
        for e, lo in enumerate((0, 8, 16, 24)):
            part = data[:, lo : lo + 8]
            torch.testing.assert_close(log_prob(weights[e], part), part["action_log_prob"])
            others = [w for i, w in enumerate(weights) if i != e]
            assert not any(torch.allclose(log_prob(w, part), part["action_log_prob"]) for w in others)


def test_flat_parameters_round_trip_exactly_and_refuse_mixed_dtypes():
    source, target = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    load_flat_parameters(target, flat_parameters(source))
    for a, b in zip(source.parameters(), target.parameters()):
        assert torch.equal(a, b)
    source.bias.data = source.bias.data.double()
    with pytest.raises(ValueError, match=r"share one dtype: they have \['torch.float32', 'torch.float64'\]"):
        flat_parameters(source)


def test_a_batch_owed_refreshes_is_not_waited_for_and_settles_with_an_abort():
    probe = CARTPOLE(num_envs=1)
    actor, _ = make_upn(probe.observation_spec, probe.action_spec)
    worker = CollectorProcess()
    worker.open(CARTPOLE, {"num_envs": 4, "seed": 0}, actor, rollout_length=8, iterations=3)
    worker.submit(actor.state_dict(), torch.get_rng_state(), [2, 4])
    with pytest.raises(RuntimeError, match="still waits for 2 refresh"):
        worker.result()
    worker.refresh(actor)
    worker.settle()  # the worker waits at step 4 until the abort; settle returns once the batch is done
    worker.submit(actor.state_dict(), torch.get_rng_state())  # the next request starts clean
    batch, _ = worker.result()
    assert batch.shape == (4, 8)
    with pytest.raises(RuntimeError, match="waits for no refresh"):
        worker.refresh(actor)
    worker.submit(actor.state_dict(), torch.get_rng_state(), [2])  # closed while it waits for a refresh:
    process = worker._process
    worker.close()
    assert process.returncode == 0  # it read the stop request where the refresh was due, not killed
