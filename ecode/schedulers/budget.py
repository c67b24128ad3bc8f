"""Conversion of a step budget into environment steps per resource unit."""

from __future__ import annotations

from ._validation import check_int


def steps_per_unit(
    total_steps: int,
    total_resource: int,
    min_resource: int,
    min_trial_steps: int,
    *,
    min_trial_reason: str = "",
) -> int:
    """Returns ``total_steps // total_resource``, the steps per resource unit.

    Guarantee: the schedule then spends ``spu * total_resource`` steps, which
    is ``<= total_steps`` and loses less than ``total_resource`` steps to the
    flooring (so at least 95% of ``total_steps`` is used whenever
    ``total_steps >= 20 * total_resource``).

    Raises a ``ValueError`` if the smallest trial (``min_resource`` units)
    would get fewer than ``min_trial_steps`` steps. The message states the
    minimum budget, ``ceil(min_trial_steps / min_resource) * total_resource``,
    which is exact: every ``total_steps`` at or above it succeeds.

    Args:
        total_steps: the whole search's environment-step budget (``>= 1``).
        total_resource: resource units the schedule spends (``>= 1``).
        min_resource: resource units of the schedule's smallest trial (``>= 1``).
        min_trial_steps: the fewest steps a trial may have (``>= 0``).
        min_trial_reason: why ``min_trial_steps`` is the minimum; shown in
            parentheses in the error message.

    Examples:
        >>> steps_per_unit(1_000_000, 423, 1, 2048)
        2364
        >>> steps_per_unit(1000, 423, 1, 2048)
        Traceback (most recent call last):
        ...
        ValueError: budget.total_steps=1000 is too small: ... the minimum is budget.total_steps=866304
    """
    total_steps = check_int(total_steps, "budget.total_steps", 1)
    total_resource = check_int(total_resource, "total_resource", 1)
    min_resource = check_int(min_resource, "min_resource", 1)
    min_trial_steps = check_int(min_trial_steps, "min_trial_steps", 0)
    spu = total_steps // total_resource
    if spu * min_resource < min_trial_steps:
        minimum = -(-min_trial_steps // min_resource) * total_resource
        reason = f" ({min_trial_reason})" if min_trial_reason else ""
        raise ValueError(
            f"budget.total_steps={total_steps} is too small: the schedule needs "
            f"{total_resource} resource units and its smallest trial "
            f"({min_resource} units) needs at least {min_trial_steps} steps"
            f"{reason}; the minimum is budget.total_steps={minimum}"
        )
    return spu
