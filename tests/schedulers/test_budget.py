import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ecode.schedulers import steps_per_unit

from ._helpers import KINDS, SPACE, run


def test_example_message():
    with pytest.raises(ValueError) as info:
        steps_per_unit(1000, 423, 1, 2048, min_trial_reason="one PPO batch")
    assert str(info.value) == (
        "budget.total_steps=1000 is too small: the schedule needs 423 resource "
        "units and its smallest trial (1 units) needs at least 2048 steps "
        "(one PPO batch); the minimum is budget.total_steps=866304"
    )


def test_minimum_is_exact():
    assert steps_per_unit(866304, 423, 1, 2048) == 2048
    with pytest.raises(ValueError, match="minimum is budget.total_steps=866304"):
        steps_per_unit(866303, 423, 1, 2048)


def test_reason_is_optional():
    with pytest.raises(ValueError) as info:
        steps_per_unit(10, 5, 1, 4, min_trial_reason="")
    assert str(info.value).endswith("needs at least 4 steps; the minimum is budget.total_steps=20")


@pytest.mark.parametrize("total_steps", [0, -1, 1.5, None])
def test_rejects_bad_total_steps(total_steps):
    with pytest.raises(ValueError, match=f"budget.total_steps={total_steps}"):
        steps_per_unit(total_steps, 423, 1, 2048)


@given(
    total_steps=st.integers(1, 10**9),
    total_resource=st.integers(1, 10**5),
    min_resource=st.integers(1, 100),
    min_trial_steps=st.integers(0, 10**4),
)
def test_minimum_budget_is_the_threshold(total_steps, total_resource, min_resource, min_trial_steps):
    minimum = -(-min_trial_steps // min_resource) * total_resource
    if total_steps >= minimum:
        spu = steps_per_unit(total_steps, total_resource, min_resource, min_trial_steps)
        assert spu == total_steps // total_resource
        assert spu * min_resource >= min_trial_steps
    else:
        with pytest.raises(ValueError, match=f"budget.total_steps={minimum}$"):
            steps_per_unit(total_steps, total_resource, min_resource, min_trial_steps)


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(KINDS),
    max_resource=st.integers(1, 300),
    eta=st.integers(2, 5),
    total_steps=st.integers(1, 10**8),
    min_trial_steps=st.integers(0, 4096),
)
@example(kind=KINDS[0], max_resource=27, eta=3, total_steps=1000, min_trial_steps=2048)
@example(kind=KINDS[0], max_resource=27, eta=3, total_steps=10**6, min_trial_steps=2048)
@example(kind=KINDS[1], max_resource=243, eta=3, total_steps=10**7 + 17, min_trial_steps=64)
@example(kind=KINDS[2], max_resource=27, eta=3, total_steps=405 * 20, min_trial_steps=0)
def test_schedules_spend_the_budget(kind, max_resource, eta, total_steps, min_trial_steps):
    """Guarantee: the asked trials spend spu * total_resource steps, which is
    <= total_steps and loses < total_resource steps to flooring; hence >= 95%
    of total_steps whenever total_steps >= 20 * total_resource."""
    scheduler = kind(SPACE, max_resource=max_resource, eta=eta)
    trials = run(scheduler)
    assert sum(t.resource for t in trials) == scheduler.total_resource
    assert min(t.resource for t in trials) == scheduler.min_resource
    try:
        spu = steps_per_unit(total_steps, scheduler.total_resource, scheduler.min_resource, min_trial_steps)
    except ValueError:
        minimum = -(-min_trial_steps // scheduler.min_resource) * scheduler.total_resource
        assert total_steps < minimum
        return
    used = sum(t.resource * spu for t in trials)
    assert used == spu * scheduler.total_resource
    assert 0 <= total_steps - used < scheduler.total_resource
    assert all(t.resource * spu >= min_trial_steps for t in trials)
    if total_steps >= 20 * scheduler.total_resource:
        assert 20 * used >= 19 * total_steps
