"""nLimb and Transform2Act-style: design distributions learned from scores."""

import json
import math

import numpy as np
import pytest

from ecode.schedulers import NLimb, Transform2ActDesign
from ecode.schedulers.design_distribution import gaussian_log_prob, gaussian_log_prob_grads
from tests.schedulers._helpers import SPACE, run, score_of

KINDS = (NLimb, Transform2ActDesign)


@pytest.mark.parametrize("kind", KINDS)
def test_finds_the_known_optimum_of_a_toy_objective(kind):
    """Best at design[0] == 0.3 (box [0, 1]); the mode ends near it, far better than the first round."""
    search = kind(SPACE, designs_per_round=8, rounds=40, seed=1)
    trials = run(search)
    first_round = [score_of(t) for t in trials if t.bracket == 0]
    best, score = search.best()
    assert best.bracket == search.rounds and best.trial_id == trials[-1].trial_id  # the mode's trial
    assert abs(best.design[0] - 0.3) < 0.05
    assert score > np.mean(first_round) + 0.1


@pytest.mark.parametrize("kind", KINDS)
def test_the_distribution_moves_towards_higher_scores(kind):
    """Rewarding large design[1] (box [-1, 1]) drives the mode to the upper end."""
    search = kind(SPACE, designs_per_round=8, rounds=30, seed=2)
    run(search, score=lambda t: t.design[1])
    assert search.best()[0].design[1] > 0.8


@pytest.mark.parametrize("kind", KINDS)
def test_budget_is_rounds_of_designs_plus_the_mode(kind):
    search = kind(SPACE, designs_per_round=4, resource=3, rounds=5, seed=0)
    trials = run(search)
    assert len(trials) == search.n_trials == 5 * 4 + 1
    assert sum(t.resource for t in trials) == search.total_resource == (5 * 4 + 1) * 3
    assert [t.bracket for t in trials] == [r for r in range(5) for _ in range(4)] + [5]
    # the default rounds spend about HyperBand's 423 units (M=27, eta=3)
    assert kind(SPACE).total_resource == (423 // 8) * 8 + 1


@pytest.mark.parametrize("kind", KINDS)
def test_a_round_is_asked_together(kind):
    search = kind(SPACE, designs_per_round=5, rounds=2, seed=0)
    rung = search.ask_rung()
    assert len(rung) == 5 and len({t.design for t in rung}) == 5
    with pytest.raises(RuntimeError, match="pending"):
        search.ask()


@pytest.mark.parametrize("kind", KINDS)
def test_designs_stay_in_the_box_and_failures_are_survived(kind):
    search = kind(SPACE, designs_per_round=4, rounds=6, init_std=3.0, seed=0)
    trials = run(search, score=lambda t: math.nan if t.trial_id % 3 == 0 else score_of(t))
    for t in trials:
        assert 0.0 <= t.design[0] <= 1.0 and -1.0 <= t.design[1] <= 1.0
    run(kind(SPACE, designs_per_round=4, rounds=3, seed=0), score=lambda t: math.nan)  # all fail: no update


@pytest.mark.parametrize("kind", KINDS)
def test_state_round_trips_through_json_at_every_round(kind):
    reference = run(kind(SPACE, designs_per_round=4, rounds=6, seed=5))
    for cut in range(0, len(reference) + 1, 3):
        original = kind(SPACE, designs_per_round=4, rounds=6, seed=5)
        for k in range(cut):
            t = original.ask()
            assert t == reference[k]
            original.tell(t, score_of(t))
        restored = kind(SPACE, designs_per_round=4, rounds=6, seed=5)
        restored.load_state_dict(json.loads(json.dumps(original.state_dict(), allow_nan=False)))
        assert restored.state_dict() == original.state_dict()
        assert run(restored) == reference[cut:]


@pytest.mark.parametrize("kind", KINDS)
def test_state_of_other_settings_is_refused(kind):
    state = kind(SPACE, lr=0.05, seed=0).state_dict()
    with pytest.raises(ValueError, match="distribution"):
        kind(SPACE, lr=0.1, seed=0).load_state_dict(state)


def test_nlimb_prunes_to_one_component():
    search = NLimb(SPACE, components=8, designs_per_round=8, rounds=16, seed=0)
    assert search.prune_every == 4  # 16 // (log2(8) + 1)
    live = []
    while rung := search.ask_rung():
        live.append(int(search._alive.sum()))
        for t in rung:
            search.tell(t, score_of(t))
    assert live[:5] == [8, 8, 8, 8, 4] and live[8] == 2 and live[12:16] == [1] * 4
    mode = search.best()[0].design
    alive = np.flatnonzero(search._alive)
    assert len(alive) == 1 and search._from_box(search._means[alive[0]][None])[0] == mode


def test_transform2act_steps_raise_ppo_clipped_surrogate():
    """Each round's epochs ascend PPO's clipped surrogate of that round's draws."""
    search = Transform2ActDesign(SPACE, designs_per_round=8, rounds=3, seed=0)
    for _ in range(3):
        old_mean, old_log_std = search._mean.copy(), search._log_std.copy()
        rung = search.ask_rung()
        u = np.stack([d for d, _ in search._draws])
        scores = np.array([score_of(t) for t in rung])
        for t in rung:
            search.tell(t, score_of(t))
        adv = (scores - scores.mean()) / scores.std()

        def surrogate(mean, log_std):
            ratio = np.exp(gaussian_log_prob(u, mean, log_std) - gaussian_log_prob(u, old_mean, old_log_std))
            return np.minimum(ratio * adv, np.clip(ratio, 0.8, 1.2) * adv).mean()

        assert surrogate(search._mean, search._log_std) > surrogate(old_mean, old_log_std) + 0.05


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"designs_per_round": 1}, "designs_per_round=1 is invalid"),
        ({"resource": 0}, "resource=0 is invalid"),
        ({"rounds": 0}, "rounds=0 is invalid"),
        ({"lr": -1.0}, "lr=-1.0 is invalid"),
        ({"init_std": 0.0}, "init_std=0.0 is invalid"),
        ({"min_std": float("nan")}, "min_std=nan is invalid"),
    ],
)
@pytest.mark.parametrize("kind", KINDS)
def test_bad_settings_are_refused_in_one_line(kind, kwargs, match):
    with pytest.raises(ValueError, match=match):
        kind(SPACE, **kwargs)


def test_kind_specific_bad_settings():
    with pytest.raises(ValueError, match="components=0 is invalid"):
        NLimb(SPACE, components=0)
    with pytest.raises(ValueError, match="clip_epsilon=1.5 is invalid"):
        Transform2ActDesign(SPACE, clip_epsilon=1.5)
    with pytest.raises(ValueError, match="ppo_epochs=0 is invalid"):
        Transform2ActDesign(SPACE, ppo_epochs=0)


def test_log_prob_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    u, mean, log_std = rng.normal(size=(5, 3)), rng.normal(size=3), rng.normal(size=3) * 0.3
    d_mean, d_log_std = gaussian_log_prob_grads(u, mean, log_std)
    eps = 1e-6
    for i in range(3):
        step = np.eye(3)[i] * eps
        numeric_mean = (gaussian_log_prob(u, mean + step, log_std) - gaussian_log_prob(u, mean - step, log_std)) / (
            2 * eps
        )
        numeric_std = (gaussian_log_prob(u, mean, log_std + step) - gaussian_log_prob(u, mean, log_std - step)) / (
            2 * eps
        )
        np.testing.assert_allclose(d_mean[:, i], numeric_mean, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(d_log_std[:, i], numeric_std, rtol=1e-5, atol=1e-7)
