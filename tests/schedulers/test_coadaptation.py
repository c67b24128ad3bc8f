"""Coadaptation: designs chosen by a value estimate (particle swarm), alternating with random ones."""

import json

import numpy as np
import pytest

from ecode.schedulers import Coadaptation, particle_swarm
from tests.schedulers._helpers import SPACE, run, score_of


def true_value(designs, start):
    return [-abs(d[0] - 0.3) for d in designs]


def make(**kwargs):
    search = Coadaptation(SPACE, **{"resource": 1, "n_trials": 9, "seed": 0, **kwargs})
    search.value_fn = true_value
    return search


def test_particle_swarm_maximises_in_the_box():
    rng = np.random.default_rng(0)
    best = particle_swarm(lambda u: -((u - np.array([0.5, -0.9, 0.0])) ** 2).sum(-1), 3, rng)
    assert np.abs(best - [0.5, -0.9, 0.0]).max() < 1e-2
    edge = particle_swarm(lambda u: u.sum(-1), 2, rng)  # optimum outside: the box's corner
    assert np.allclose(edge, [1.0, 1.0])


def test_optimised_designs_alternate_with_random_ones_and_find_the_optimum():
    search = make()
    trials = run(search)
    assert [search.optimised(k) for k in range(9)] == [False] * 3 + [True, False] * 3
    for k in (3, 5, 7):  # the maximiser of the value estimate
        assert abs(trials[k].design[0] - 0.3) < 0.01
    assert abs(search.best()[0].design[0] - 0.3) < 0.01
    assert max(score_of(t) for t in trials[:3]) < search.best()[1]


def test_value_fn_sees_the_last_trained_design():
    seen = []
    search = Coadaptation(SPACE, resource=1, n_trials=5, initial_random=2, seed=0)
    search.value_fn = lambda designs, start: seen.append(start) or [0.0] * len(designs)
    trials = run(search)
    assert seen and all(s == trials[1].design for s in seen[:31])  # one swarm, before design 2


def test_without_a_value_fn_the_first_optimised_design_says_what_it_needs():
    search = Coadaptation(SPACE, resource=1, n_trials=5, initial_random=1, seed=0)
    with pytest.raises(RuntimeError, match="needs value_fn"):
        run(search)


def test_budget_and_default_trials():
    search = make(resource=3, n_trials=7)
    trials = run(search)
    assert len(trials) == 7 and sum(t.resource for t in trials) == search.total_resource == 21
    assert Coadaptation(SPACE).total_resource == (423 // 9) * 9  # about HyperBand's budget (M=27, eta=3)


def test_state_round_trips_through_json():
    reference = run(make())
    for cut in range(len(reference) + 1):
        original = make()
        for k in range(cut):
            t = original.ask()
            assert t == reference[k]
            original.tell(t, score_of(t))
        restored = make()
        restored.load_state_dict(json.loads(json.dumps(original.state_dict(), allow_nan=False)))
        assert run(restored) == reference[cut:]
    with pytest.raises(ValueError, match="coadaptation"):
        make(particles=8).load_state_dict(make().state_dict())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"resource": 0}, "resource=0 is invalid"),
        ({"n_trials": 0}, "n_trials=0 is invalid"),
        ({"initial_random": 0}, "initial_random=0 is invalid"),
        ({"particles": 1}, "particles=1 is invalid"),
        ({"iterations": 0}, "iterations=0 is invalid"),
    ],
)
def test_bad_settings_are_refused_in_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Coadaptation(SPACE, **kwargs)
