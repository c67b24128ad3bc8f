"""Coadaptation (Luck et al., CoRL 2020): designs chosen by the learned critic.

One policy is trained on one design at a time (the runner gives it the shared
UPN). After each trial the next design is chosen: it alternates between a
design that maximises the critic's value estimate ``V(s, θ)`` averaged over
start states (found by particle swarm optimisation) and a uniformly random
design, for exploration. The value estimate is a callable the runner binds
(:attr:`Coadaptation.value_fn`), so this module needs no RL code.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ._validation import check_int
from .base import Scheduler
from .brackets import hyperband_brackets, total_resource

#: ``value_fn(designs, start_design) -> values``: the critic's mean value of each design
#: (own units) over start states of ``start_design`` (the design trained last)
ValueFn = Callable[[Sequence[Sequence[float]], Sequence[float]], Sequence[float]]


def particle_swarm(
    objective: Callable[[np.ndarray], np.ndarray],
    dim: int,
    rng: np.random.Generator,
    particles: int = 700,
    iterations: int = 250,
    inertia: float = 0.9,
    cognitive: float = 0.5,
    social: float = 0.3,
) -> np.ndarray:
    """Maximises ``objective`` (a batch ``[particles, dim]`` -> ``[particles]``) over ``[-1, 1]^dim``.

    Global-best particle swarm optimisation with positions clipped to the box;
    written here because scipy's optimisers are not a dependency of the
    search (and have no swarm). The defaults are those of Coadaptation's own
    code (pyswarms' ``GlobalBestPSO`` with 700 particles, 250 iterations,
    ``w=0.9, c1=0.5, c2=0.3``).

    Examples:
        >>> rng = np.random.default_rng(0)
        >>> x = particle_swarm(lambda u: -((u - 0.25) ** 2).sum(-1), 2, rng, particles=32, iterations=30)
        >>> bool(np.abs(x - 0.25).max() < 1e-2)
        True
    """
    x = rng.uniform(-1.0, 1.0, size=(particles, dim))
    v = rng.uniform(-0.2, 0.2, size=(particles, dim))
    values = np.asarray(objective(x), dtype=float)
    own_best, own_value = x.copy(), values.copy()
    best = x[int(np.argmax(values))].copy()
    for _ in range(iterations):
        r1, r2 = rng.random((particles, dim)), rng.random((particles, dim))
        v = inertia * v + cognitive * r1 * (own_best - x) + social * r2 * (best - x)
        x = np.clip(x + v, -1.0, 1.0)
        values = np.asarray(objective(x), dtype=float)
        better = values > own_value
        own_best[better], own_value[better] = x[better], values[better]
        best = own_best[int(np.argmax(own_value))].copy()
    return best


class Coadaptation(Scheduler):
    """Coadaptation: alternate training a design with choosing the next by the critic.

    ``n_trials`` trials of ``resource`` units each, one at a time: the first
    ``initial_random`` designs are uniform draws; after that the designs
    alternate between the maximiser of :attr:`value_fn` (particle swarm over
    the normalised box) and a uniform draw. The result is the best-scored
    trial, as for the other schedulers. The runner binds :attr:`value_fn` to
    the shared critic (:meth:`ecode.upn.PPOTrainer.design_values`).

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        resource: resource units of each trial.
        n_trials: trials in all; default ``total_resource(hyperband_brackets(max_resource, eta)) // resource``
            (about HyperBand's budget).
        initial_random: uniform designs before the first optimised one.
        particles, iterations: the particle swarm's size and steps.
        inertia, cognitive, social: the swarm's velocity weights (``w``, ``c1``, ``c2``); the defaults are
            Coadaptation's own (see :func:`particle_swarm`).
        max_resource, eta: only used for the default ``n_trials``.
        seed: seed of the draws and the swarm.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> search = Coadaptation(space, resource=1, n_trials=6, particles=32, iterations=30, seed=0)
        >>> search.value_fn = lambda designs, start: [-abs(d[0] - 0.3) for d in designs]
        >>> while (trial := search.ask()) is not None:
        ...     search.tell(trial, -abs(trial.design[0] - 0.3))
        >>> best, score = search.best()
        >>> round(best.design[0], 2)
        0.3
    """

    #: the runner binds this to the shared critic's value estimate
    needs_value_fn = True

    def __init__(
        self,
        space: Any,
        resource: int = 9,
        n_trials: int | None = None,
        initial_random: int = 3,
        particles: int = 700,
        iterations: int = 250,
        inertia: float = 0.9,
        cognitive: float = 0.5,
        social: float = 0.3,
        max_resource: int = 27,
        eta: int = 3,
        seed: int = 0,
    ) -> None:
        self.resource = check_int(resource, "resource", 1)
        if n_trials is None:
            budget = total_resource(
                hyperband_brackets(check_int(max_resource, "max_resource", 1), check_int(eta, "eta", 2))
            )
            n_trials = max(1, budget // self.resource)
        self.n_trials_total = check_int(n_trials, "n_trials", 1)
        self.initial_random = check_int(initial_random, "initial_random", 1)
        self.particles = check_int(particles, "particles", 2)
        self.iterations = check_int(iterations, "iterations", 1)
        for name, value in (("inertia", inertia), ("cognitive", cognitive), ("social", social)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value < 10:
                raise ValueError(f"{name}={value!r} is invalid: must be a number in [0, 10)")
        self.inertia, self.cognitive, self.social = float(inertia), float(cognitive), float(social)
        self.value_fn: ValueFn | None = None
        super().__init__(space, [(k, [(1, self.resource)]) for k in range(self.n_trials_total)], seed=seed)

    def optimised(self, k: int) -> bool:
        """Whether the ``k``-th design (0-based) is the critic's maximiser (else a uniform draw)."""
        return k >= self.initial_random and (k - self.initial_random) % 2 == 0

    def _new_designs(self, n: int) -> list[tuple[float, ...]]:
        k = self._bracket_pos
        if not self.optimised(k):
            return super()._new_designs(n)
        if self.value_fn is None:
            raise RuntimeError(
                "Coadaptation needs value_fn (designs, start_design) -> values before its "
                f"design {k}: bind it, e.g. scheduler.value_fn = trainer.design_values"
            )
        start = self._trials[max(self._trials)].design  # the design trained last

        def objective(u: np.ndarray) -> np.ndarray:
            return np.asarray(self.value_fn(self._from_box(u), start), dtype=float)

        best = particle_swarm(
            objective,
            len(self._names),
            self._rng,
            self.particles,
            self.iterations,
            self.inertia,
            self.cognitive,
            self.social,
        )
        return self._from_box(best[None])

    def _config(self) -> dict[str, Any]:
        config = super()._config()
        config["coadaptation"] = {
            "initial_random": self.initial_random,
            "particles": self.particles,
            "iterations": self.iterations,
            "swarm_weights": [self.inertia, self.cognitive, self.social],
        }
        return config
