"""Co-design by a learned design distribution: nLimb and Transform2Act-style.

Both methods train one policy shared by every design (the runner gives them
the shared UPN) while a distribution over designs learns from the returns
the policy gets on designs drawn from it. Here they are schedulers: each
*round* is one bracket of ``designs_per_round`` trials drawn from the
distribution, all at the same resource (the runner trains them together in
one batched env, one design per group of sub-envs); when a round is told,
the distribution takes a gradient step on the round's ``(design, score)``
pairs. A last one-trial round trains and scores the distribution's mode,
which is the search's result (:meth:`DesignDistributionSearch.best`).

The distribution lives in the normalised box ``u ∈ [-1, 1]^d``; a draw
outside it is clipped to the box when it becomes a design (its log-density
stays that of the unclipped draw, as for clipped continuous actions).

In the original methods a design is drawn per *episode*. The batched envs
hold a design per sub-env for a whole trial, so here a design is drawn per
group of sub-envs per round, and scored by the mean return of its episodes.

The gradients are written by hand (numpy) because the search must not
depend on torch: a scheduler is pure search logic.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from ._validation import check_float, check_int
from .base import Scheduler
from .brackets import hyperband_brackets, total_resource


class _Adam:
    """Adam ascent on a dict of numpy arrays (state JSON-able through :meth:`state_dict`)."""

    def __init__(self, params: dict[str, np.ndarray], lr: float, betas=(0.9, 0.999), eps=1e-8):
        self.lr, self.betas, self.eps = lr, betas, eps
        self.t = 0
        self.m = {k: np.zeros_like(v) for k, v in params.items()}
        self.v = {k: np.zeros_like(v) for k, v in params.items()}

    def ascend(self, params: dict[str, np.ndarray], grads: dict[str, np.ndarray]) -> None:
        self.t += 1
        b1, b2 = self.betas
        for k, g in grads.items():
            self.m[k] = b1 * self.m[k] + (1 - b1) * g
            self.v[k] = b2 * self.v[k] + (1 - b2) * g * g
            m_hat = self.m[k] / (1 - b1**self.t)
            v_hat = self.v[k] / (1 - b2**self.t)
            params[k] = params[k] + self.lr * m_hat / (np.sqrt(v_hat) + self.eps)

    def state_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "m": {k: v.tolist() for k, v in self.m.items()},
            "v": {k: v.tolist() for k, v in self.v.items()},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.t = int(state["t"])
        self.m = {k: np.asarray(v, dtype=float) for k, v in state["m"].items()}
        self.v = {k: np.asarray(v, dtype=float) for k, v in state["v"].items()}


def _advantages(scores: np.ndarray) -> np.ndarray | None:
    """Scores standardised over the round (failures, ``-inf``, count as the round's worst).

    The mean is the baseline: the design stage has a single state, so its
    value is the expected return, estimated by the round's mean. ``None``
    when the round carries no signal (all failed or all equal).
    """
    finite = np.isfinite(scores)
    if not finite.any():
        return None
    scores = np.where(finite, scores, scores[finite].min())
    std = scores.std()
    if std < 1e-12:
        return None
    return (scores - scores.mean()) / std


def gaussian_log_prob_grads(u: np.ndarray, mean: np.ndarray, log_std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gradients of :func:`gaussian_log_prob` at each ``u`` (``[..., dim]``): ``(d/d mean, d/d log_std)``, per dim.

    Examples:
        >>> d_mean, d_log_std = gaussian_log_prob_grads(np.array([1.0]), np.zeros(1), np.zeros(1))
        >>> float(d_mean[0]), float(d_log_std[0])
        (1.0, 0.0)
    """
    inv_var = np.exp(-2 * log_std)
    diff = u - mean
    return diff * inv_var, diff * diff * inv_var - 1.0


def gaussian_log_prob(u: np.ndarray, mean: np.ndarray, log_std: np.ndarray) -> np.ndarray:
    """Log-density of ``u`` (``[..., dim]``) under a diagonal Gaussian of ``mean`` and ``log_std``, summed over dims.

    Examples:
        >>> round(float(gaussian_log_prob(np.zeros(1), np.zeros(1), np.zeros(1))), 4)
        -0.9189
    """
    z = (u - mean) / np.exp(log_std)
    return -0.5 * (z * z).sum(-1) - log_std.sum(-1) - 0.5 * u.shape[-1] * math.log(2 * math.pi)


class DesignDistributionSearch(Scheduler):
    """Rounds of designs drawn from a learned distribution, then its mode.

    Subclasses hold the distribution (:meth:`_draw`, :meth:`_learn`,
    :meth:`_mode`, :meth:`_dist_state`, :meth:`_load_dist_state`).

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        init_std: initial std of the distribution (of each component), in the normalised box (width 2).
        min_std: the std never shrinks below this.
        lr: Adam step size on the distribution's means and log-stds.
        designs_per_round: designs drawn (and trained together) per round.
        resource: resource units of each trial.
        rounds: rounds of draws before the mode's trial; default: about
            HyperBand's total resource (``max_resource``, ``eta``), that is
            ``total_resource(hyperband_brackets(max_resource, eta)) // (designs_per_round * resource)``.
        max_resource, eta: only used for the default ``rounds``.
        seed: seed of the draws.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> search = NLimb(space, designs_per_round=4, rounds=3)  # a subclass
        >>> [(bracket, rungs) for bracket, rungs in search.schedule]
        [(0, ((4, 1),)), (1, ((4, 1),)), (2, ((4, 1),)), (3, ((1, 1),))]
        >>> len(search.ask_rung()), search.n_trials
        (4, 13)
    """

    def __init__(
        self,
        space: Any,
        init_std: float = 0.5,
        min_std: float = 0.05,
        lr: float = 0.05,
        designs_per_round: int = 8,
        resource: int = 1,
        rounds: int | None = None,
        max_resource: int = 27,
        eta: int = 3,
        seed: int = 0,
    ) -> None:
        self.init_std = check_float(init_std, "init_std", 0.0)
        self.min_std = check_float(min_std, "min_std", 0.0)
        self.lr = check_float(lr, "lr", 0.0)
        self.designs_per_round = check_int(designs_per_round, "designs_per_round", 2)
        self.resource = check_int(resource, "resource", 1)
        if rounds is None:
            budget = total_resource(
                hyperband_brackets(check_int(max_resource, "max_resource", 1), check_int(eta, "eta", 2))
            )
            rounds = max(1, budget // (self.designs_per_round * self.resource))
        self.rounds = check_int(rounds, "rounds", 1)
        schedule = [(r, [(self.designs_per_round, self.resource)]) for r in range(self.rounds)]
        schedule.append((self.rounds, [(1, self.resource)]))  # the mode's trial
        self._draw_rng = np.random.Generator(np.random.PCG64(check_int(seed, "seed", 0) + 1))
        self._init_distribution(len(space.names), self._draw_rng)
        super().__init__(space, schedule, seed=seed)

    # -- the schedule -------------------------------------------------------------
    def _new_designs(self, n: int) -> list[tuple[float, ...]]:
        self._draws = self._draw(n) if self._bracket_pos < self.rounds else [(self._mode(), -1)]
        return self._from_box(np.stack([u for u, _ in self._draws]))

    def _finish_rung(self) -> None:
        if self._bracket_pos < self.rounds:
            scores = np.array([self._scores[t] for t in self._batch_trial_ids], dtype=float)
            advantages = _advantages(scores)
            if advantages is not None:
                self._learn(self._draws, advantages, scores)
        super()._finish_rung()

    def best(self):
        """The mode's trial once it is told (the search's result); before that, the best told trial."""
        mode_trial = self.n_trials - 1  # trial ids run 0, 1, ... in ask order; the mode's is the last
        if mode_trial in self._scores:
            return self._trials[mode_trial], self._scores[mode_trial]
        return super().best()

    # -- state --------------------------------------------------------------------
    def _config(self) -> dict[str, Any]:
        config = super()._config()
        shared = {"init_std": self.init_std, "min_std": self.min_std, "lr": self.lr}
        config["distribution"] = {**self._hyperparameters(), **shared}
        return config

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["distribution"] = {
            "params": copy.deepcopy(self._dist_state()),
            "draw_rng": copy.deepcopy(self._draw_rng.bit_generator.state),
            "draws": [[list(map(float, u)), int(c)] for u, c in self._draws] if self._batch is not None else None,
        }
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        dist = state["distribution"]
        self._load_dist_state(dist["params"])
        self._draw_rng = np.random.Generator(np.random.PCG64())
        self._draw_rng.bit_generator.state = copy.deepcopy(dist["draw_rng"])
        self._draws = [(np.asarray(u, dtype=float), int(c)) for u, c in dist["draws"]] if dist["draws"] else []

    # -- the distribution (subclasses) ----------------------------------------------
    def _init_distribution(self, dim: int, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def _draw(self, n: int) -> list[tuple[np.ndarray, int]]:
        """``n`` draws ``(u, component)`` in the normalised box."""
        raise NotImplementedError

    def _learn(self, draws, advantages: np.ndarray, scores: np.ndarray) -> None:
        raise NotImplementedError

    def _mode(self) -> np.ndarray:
        raise NotImplementedError

    def _hyperparameters(self) -> dict[str, Any]:
        raise NotImplementedError

    def _dist_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def _load_dist_state(self, state: dict[str, Any]) -> None:
        raise NotImplementedError


class NLimb(DesignDistributionSearch):
    """nLimb (Schaff et al., ICRA 2019): a Gaussian mixture over designs, pruned to one.

    The mixture keeps uniform weights over its live components; each round
    draws its designs from the live components in turn (stratified, so each
    is tried about equally) and each component's mean and log-std take an
    Adam step of the policy gradient ``E[A ∇ log N(u | μ_c, σ_c)]`` over its
    own draws (``A``: the round's standardised scores). Every
    ``rounds // (log2(components) + 1)`` rounds the half of the live
    components with the lowest mean score since the last pruning is
    eliminated, so one component is left for the last part of the search;
    the final design is its mean (the mixture's mode).

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        components: initial mixture components (a power of two works best).
        **search: :class:`DesignDistributionSearch`'s arguments (``init_std``,
            ``min_std``, ``lr``, ``designs_per_round``, ``resource``, ``rounds``,
            ``max_resource``, ``eta``, ``seed``).

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> search = NLimb(space, components=4, designs_per_round=8, rounds=40, seed=0)
        >>> while (trial := search.ask()) is not None:
        ...     search.tell(trial, -abs(trial.design[0] - 0.3))
        >>> best, score = search.best()
        >>> abs(best.design[0] - 0.3) < 0.1, search.total_resource
        (True, 321)
    """

    def __init__(self, space: Any, components: int = 4, **search: Any) -> None:
        self.components = check_int(components, "components", 1)
        super().__init__(space, **search)
        self.prune_every = max(1, self.rounds // (math.ceil(math.log2(self.components)) + 1))

    def _init_distribution(self, dim: int, rng: np.random.Generator) -> None:
        self._means = rng.uniform(-1.0, 1.0, size=(self.components, dim))
        self._log_stds = np.full((self.components, dim), math.log(self.init_std))
        self._alive = np.ones(self.components, dtype=bool)
        self._score_sum = np.zeros(self.components)
        self._score_count = np.zeros(self.components)
        self._adam = _Adam({"means": self._means, "log_stds": self._log_stds}, self.lr)

    def _draw(self, n: int) -> list[tuple[np.ndarray, int]]:
        live = np.flatnonzero(self._alive)
        order = live[self._draw_rng.permutation(len(live))]
        draws = []
        for k in range(n):
            c = int(order[k % len(order)])
            u = self._means[c] + np.exp(self._log_stds[c]) * self._draw_rng.standard_normal(self._means.shape[1])
            draws.append((u, c))
        return draws

    def _learn(self, draws, advantages: np.ndarray, scores: np.ndarray) -> None:
        grads = {"means": np.zeros_like(self._means), "log_stds": np.zeros_like(self._log_stds)}
        finite = np.where(np.isfinite(scores), scores, np.nan)
        for (u, c), a, s in zip(draws, advantages, finite):
            d_mean, d_log_std = gaussian_log_prob_grads(u, self._means[c], self._log_stds[c])
            grads["means"][c] += a * d_mean / len(draws)
            grads["log_stds"][c] += a * d_log_std / len(draws)
            if not np.isnan(s):
                self._score_sum[c] += s
                self._score_count[c] += 1
        params = {"means": self._means, "log_stds": self._log_stds}
        self._adam.ascend(params, grads)
        self._means = params["means"]
        self._log_stds = np.maximum(params["log_stds"], math.log(self.min_std))
        done = self._bracket_pos + 1
        if done % self.prune_every == 0 and self._alive.sum() > 1:
            self._prune()

    def _prune(self) -> None:
        """Eliminates the live half with the lowest mean score since the last pruning."""
        live = np.flatnonzero(self._alive)
        mean = np.where(
            self._score_count[live] > 0, self._score_sum[live] / np.maximum(self._score_count[live], 1), -np.inf
        )
        keep = max(1, len(live) // 2)
        ranked = live[np.argsort(-mean, kind="stable")]
        self._alive[ranked[keep:]] = False
        self._score_sum[:] = 0.0
        self._score_count[:] = 0.0

    def _mode(self) -> np.ndarray:
        live = np.flatnonzero(self._alive)
        if len(live) == 1:
            return self._means[live[0]].copy()
        # several left (a short search): the live component with the best mean score
        mean = self._score_sum[live] / np.maximum(self._score_count[live], 1)
        return self._means[live[int(np.argmax(mean))]].copy()

    def _hyperparameters(self) -> dict[str, Any]:
        return {
            "kind": "nlimb",
            "components": self.components,
        }

    def _dist_state(self) -> dict[str, Any]:
        return {
            "means": self._means.tolist(),
            "log_stds": self._log_stds.tolist(),
            "alive": self._alive.tolist(),
            "score_sum": self._score_sum.tolist(),
            "score_count": self._score_count.tolist(),
            "adam": self._adam.state_dict(),
        }

    def _load_dist_state(self, state: dict[str, Any]) -> None:
        self._means = np.asarray(state["means"], dtype=float)
        self._log_stds = np.asarray(state["log_stds"], dtype=float)
        self._alive = np.asarray(state["alive"], dtype=bool)
        self._score_sum = np.asarray(state["score_sum"], dtype=float)
        self._score_count = np.asarray(state["score_count"], dtype=float)
        self._adam.load_state_dict(state["adam"])


class Transform2ActDesign(DesignDistributionSearch):
    """Transform2Act-style (Yuan et al., ICLR 2022) with the skeleton fixed: a PPO design stage.

    As in the paper's comparison, Transform2Act's skeleton stage is frozen
    and its attribute stage chooses θ: the first action of an episode is a
    design drawn from a Gaussian policy ``N(μ, σ)`` over the normalised box,
    and control follows with the shared, design-conditioned policy. The
    design stage has one state (the fixed skeleton), so its policy is a
    state-free Gaussian, its value is a scalar (estimated by the round's mean
    score) and its advantage is the design's score minus that mean,
    standardised. Each round, ``ppo_epochs`` Adam steps ascend PPO's clipped
    surrogate ``mean(min(ρA, clip(ρ, 1-ε, 1+ε)A))`` with
    ``ρ = π_new(u) / π_old(u)``. The final design is the mean ``μ``.

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        ppo_epochs: Adam steps per round on the round's draws.
        clip_epsilon: PPO's ratio clip ``ε``.
        **search: :class:`DesignDistributionSearch`'s arguments (``init_std``,
            ``min_std``, ``lr``, ``designs_per_round``, ``resource``, ``rounds``,
            ``max_resource``, ``eta``, ``seed``); the mean starts at the box centre.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> search = Transform2ActDesign(space, designs_per_round=8, rounds=40, seed=0)
        >>> while (trial := search.ask()) is not None:
        ...     search.tell(trial, -abs(trial.design[0] - 0.3))
        >>> best, score = search.best()
        >>> abs(best.design[0] - 0.3) < 0.1
        True
    """

    def __init__(self, space: Any, ppo_epochs: int = 10, clip_epsilon: float = 0.2, **search: Any) -> None:
        self.ppo_epochs = check_int(ppo_epochs, "ppo_epochs", 1)
        self.clip_epsilon = check_float(clip_epsilon, "clip_epsilon", 0.0, 1.0)
        super().__init__(space, **search)

    def _init_distribution(self, dim: int, rng: np.random.Generator) -> None:
        self._mean = np.zeros(dim)
        self._log_std = np.full(dim, math.log(self.init_std))
        self._adam = _Adam({"mean": self._mean, "log_std": self._log_std}, self.lr)

    def _draw(self, n: int) -> list[tuple[np.ndarray, int]]:
        std = np.exp(self._log_std)
        return [(self._mean + std * self._draw_rng.standard_normal(len(self._mean)), 0) for _ in range(n)]

    def _learn(self, draws, advantages: np.ndarray, scores: np.ndarray) -> None:
        u = np.stack([d for d, _ in draws])
        old = gaussian_log_prob(u, self._mean, self._log_std)
        params = {"mean": self._mean, "log_std": self._log_std}
        eps = self.clip_epsilon
        for _ in range(self.ppo_epochs):
            ratio = np.exp(gaussian_log_prob(u, params["mean"], params["log_std"]) - old)
            # the clipped term has no gradient where it is the smaller one
            live = np.where(advantages >= 0, ratio < 1 + eps, ratio > 1 - eps)
            weight = (live * ratio * advantages)[:, None] / len(u)  # d(ρA)/dθ = ρA ∇ log π
            d_mean, d_log_std = gaussian_log_prob_grads(u, params["mean"], params["log_std"])
            grads = {"mean": (weight * d_mean).sum(0), "log_std": (weight * d_log_std).sum(0)}
            self._adam.ascend(params, grads)
            params["log_std"] = np.maximum(params["log_std"], math.log(self.min_std))
        self._mean, self._log_std = params["mean"], params["log_std"]

    def _mode(self) -> np.ndarray:
        return self._mean.copy()

    def _hyperparameters(self) -> dict[str, Any]:
        return {
            "kind": "transform2act",
            "ppo_epochs": self.ppo_epochs,
            "clip_epsilon": self.clip_epsilon,
        }

    def _dist_state(self) -> dict[str, Any]:
        return {"mean": self._mean.tolist(), "log_std": self._log_std.tolist(), "adam": self._adam.state_dict()}

    def _load_dist_state(self, state: dict[str, Any]) -> None:
        self._mean = np.asarray(state["mean"], dtype=float)
        self._log_std = np.asarray(state["log_std"], dtype=float)
        self._adam.load_state_dict(state["adam"])
