"""Random search: fresh designs, each trained with the full resource."""

from __future__ import annotations

from typing import Any

from ._validation import check_int
from .base import Scheduler
from .brackets import hyperband_brackets, total_resource


class RandomSearch(Scheduler):
    """Evaluates ``n_trials`` independent random designs at ``max_resource``.

    Every trial has ``bracket = rung = 0`` and ``config_id = trial_id``. All
    trials may be outstanding at once.

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        max_resource: resource units of each trial (int ``>= 1``).
        eta: only used for the default ``n_trials`` (int ``>= 2``).
        n_trials: number of trials; default
            ``total_resource(hyperband_brackets(max_resource, eta)) // max_resource``,
            i.e. about HyperBand's budget.
        seed: seed of the design sampler.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> rs = RandomSearch(space, max_resource=27, eta=3)
        >>> rs.n_trials, rs.total_resource
        (15, 405)
        >>> rs.ask().resource
        27
    """

    def __init__(
        self,
        space: Any,
        max_resource: int = 27,
        eta: int = 3,
        n_trials: int | None = None,
        seed: int = 0,
    ) -> None:
        self.max_resource = check_int(max_resource, "max_resource", 1)
        self.eta = check_int(eta, "eta", 2)
        if n_trials is None:
            hb_total = total_resource(hyperband_brackets(self.max_resource, self.eta))
            n_trials = hb_total // self.max_resource
        n_trials = check_int(n_trials, "n_trials", 1)
        super().__init__(space, [(0, [(n_trials, self.max_resource)])], seed=seed)
