"""The ask/tell engine shared by every scheduler.

A :class:`Scheduler` walks a fixed schedule: a sequence of brackets, each a
list of rungs ``(n_i, r_i)``. When a bracket starts, ``n_0`` fresh designs
are sampled uniformly from the design space; they are asked at ``r_0``.
When every trial of rung ``i`` has been told, the best ``n_{i+1}`` of them
(score descending, ties broken by earlier ``trial_id``) are asked again at
``r_{i+1}``, keeping their ``config_id``, in rank order. Subclasses only
choose the schedule.
"""

from __future__ import annotations

import copy
import json
import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validation import check_int
from .trial import Trial

STATE_VERSION = 1


def encode_score(score: float) -> float | str:
    """Returns ``score`` in strict-JSON form: ``"-inf"``/``"inf"`` for infinities."""
    if math.isinf(score):
        return "-inf" if score < 0 else "inf"
    return score


def decode_score(value: float | str) -> float:
    """Inverts :func:`encode_score`."""
    if value == "-inf":
        return -math.inf
    if value == "inf":
        return math.inf
    return float(value)


def _read_space(space: Any) -> tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]:
    try:
        names, low, high = space.names, space.low, space.high
    except AttributeError as err:
        raise TypeError(f"space={space!r} is invalid: it must have .names, .low and .high") from err
    names = tuple(str(n) for n in names)
    low = tuple(float(x) for x in low)
    high = tuple(float(x) for x in high)
    if not (len(names) == len(low) == len(high)):
        raise ValueError(
            f"space has {len(names)} names, {len(low)} lows and {len(high)} highs: they must have the same length"
        )
    for name, lo, hi in zip(names, low, high):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(
                f"space bounds for {name!r} are invalid: low={lo}, high={hi}; they must be finite with low <= high"
            )
    return names, low, high


def _read_schedule(
    schedule: Sequence[tuple[int, Sequence[tuple[int, int]]]],
) -> tuple[tuple[int, tuple[tuple[int, int], ...]], ...]:
    out = []
    for bracket, rungs in schedule:
        bracket = check_int(bracket, "bracket", 0)
        rungs = tuple((check_int(n, "n_i", 1), check_int(r, "r_i", 1)) for n, r in rungs)
        if not rungs:
            raise ValueError(f"bracket {bracket} has no rungs: it needs at least one")
        for (n, _), (n_next, _) in zip(rungs, rungs[1:]):
            if n_next > n:
                raise ValueError(
                    f"bracket {bracket} promotes {n_next} of {n} configs: n_i must not increase from rung to rung"
                )
        out.append((bracket, rungs))
    if not out:
        raise ValueError("schedule is empty: it needs at least one bracket")
    return tuple(out)


class Scheduler:
    """Ask/tell search over designs along a fixed multi-fidelity schedule.

    ``ask()`` returns the next :class:`Trial` (``None`` once the search is
    finished); ``tell(trial, score)`` records its score (higher is better;
    NaN counts as a failure, ``-inf``). All trials of the current rung may be
    outstanding at once; asking beyond them before they are all told raises
    ``RuntimeError``.

    Args:
        space: duck-typed design space with ``.names`` (tuple of str) and
            ``.low``/``.high`` (tuples of floats, one per parameter).
        schedule: the brackets in visiting order, each
            ``(bracket_label, [(n_0, r_0), ..., (n_F, r_F)])``.
        seed: seed of the ``numpy.random.Generator`` (PCG64) that samples designs.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> sched = Scheduler(space, [(0, [(4, 1), (2, 2), (1, 4)])], seed=0)
        >>> while (trial := sched.ask()) is not None:
        ...     sched.tell(trial, -abs(trial.design[0] - 0.3))
        >>> best, score = sched.best()
        >>> best.resource, sched.total_resource, sched.finished
        (4, 12, True)
    """

    def __init__(
        self,
        space: Any,
        schedule: Sequence[tuple[int, Sequence[tuple[int, int]]]],
        seed: int = 0,
    ) -> None:
        self._names, self._low, self._high = _read_space(space)
        self._schedule = _read_schedule(schedule)
        self.seed = check_int(seed, "seed", 0)
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._next_trial_id = 0
        self._next_config_id = 0
        self._trials: dict[int, Trial] = {}  # every asked trial
        self._scores: dict[int, float] = {}  # told trials only
        self._bracket_pos = 0
        self._rung_pos = 0
        # The current rung: (config_id, design) in ask order; None when finished.
        self._batch: list[tuple[int, tuple[float, ...]]] | None = None
        self._batch_trial_ids: list[int] = []
        self._batch_told = 0
        self._start_bracket()

    # ------------------------------------------------------------------ schedule
    @property
    def schedule(self) -> tuple[tuple[int, tuple[tuple[int, int], ...]], ...]:
        """The brackets in visiting order, as ``(bracket, ((n_i, r_i), ...))``."""
        return self._schedule

    @property
    def total_resource(self) -> int:
        """Sum of ``resource`` over every trial the search will ask."""
        return sum(n * r for _, rungs in self._schedule for n, r in rungs)

    @property
    def min_resource(self) -> int:
        """The smallest ``resource`` of any trial the search will ask."""
        return min(r for _, rungs in self._schedule for _, r in rungs)

    @property
    def n_trials(self) -> int:
        """How many trials the search will ask in all."""
        return sum(n for _, rungs in self._schedule for n, _ in rungs)

    @property
    def finished(self) -> bool:
        """True once every trial of the schedule has been asked and told."""
        return self._batch is None

    @property
    def pending(self) -> tuple[Trial, ...]:
        """Trials asked but not yet told, in ask order."""
        return tuple(self._trials[t] for t in self._batch_trial_ids if t not in self._scores)

    @property
    def results(self) -> tuple[tuple[Trial, float], ...]:
        """Every told ``(trial, score)``, in ``trial_id`` order."""
        return tuple((self._trials[t], self._scores[t]) for t in sorted(self._scores))

    # ------------------------------------------------------------------ ask/tell
    def ask(self) -> Trial | None:
        """Returns the next trial to evaluate, or ``None`` when finished."""
        if self._batch is None:
            return None
        k = len(self._batch_trial_ids)
        bracket, rungs = self._schedule[self._bracket_pos]
        if k == len(self._batch):
            waiting = [t.trial_id for t in self.pending]
            raise RuntimeError(
                f"all {k} trials of bracket {bracket} rung {self._rung_pos} are "
                f"asked and trial_ids {waiting} are pending: tell the pending "
                "trials first, then ask again"
            )
        config_id, design = self._batch[k]
        trial = Trial(
            trial_id=self._next_trial_id,
            config_id=config_id,
            bracket=bracket,
            rung=self._rung_pos,
            design=design,
            resource=rungs[self._rung_pos][1],
        )
        self._next_trial_id += 1
        self._trials[trial.trial_id] = trial
        self._batch_trial_ids.append(trial.trial_id)
        return trial

    def ask_rung(self) -> list[Trial]:
        """Asks every trial of the current rung not asked yet (``[]`` when finished).

        The trials of one rung have the same resource and do not depend on each
        other's scores, so they can be evaluated together, e.g. as one batch of
        envs with a different design per sub-env.
        """
        if self._batch is None:
            return []
        return [self.ask() for _ in range(len(self._batch) - len(self._batch_trial_ids))]

    def tell(self, trial: Trial, score: float) -> None:
        """Records the score of an asked trial.

        Args:
            trial: a trial returned by :meth:`ask` (or an equal one).
            score: higher is better; NaN is stored as ``-inf`` (a failure).
        """
        tid = getattr(trial, "trial_id", None)
        if tid in self._scores:
            raise ValueError(f"trial_id={tid} was already told: tell each trial once")
        if tid not in self._trials or self._trials[tid] != trial:
            raise ValueError(f"trial={trial!r} is unknown: only trials returned by ask() can be told")
        if isinstance(score, bool) or not isinstance(score, numbers.Real):
            raise ValueError(f"score={score!r} is invalid: score must be a real number")
        score = float(score)
        self._scores[tid] = -math.inf if math.isnan(score) else score
        self._batch_told += 1
        if self._batch_told == len(self._batch):
            self._finish_rung()

    def best(self) -> tuple[Trial, float]:
        """Returns the told ``(trial, score)`` with the highest score.

        Ties are broken by larger ``resource``, then earlier ``trial_id``.
        """
        if not self._scores:
            raise RuntimeError("best() needs at least one told trial: none was told yet")
        tid = max(
            self._scores,
            key=lambda t: (self._scores[t], self._trials[t].resource, -t),
        )
        return self._trials[tid], self._scores[tid]

    # ------------------------------------------------------------------ internals
    def _start_bracket(self) -> None:
        self._rung_pos = 0
        self._batch_trial_ids = []
        self._batch_told = 0
        if self._bracket_pos >= len(self._schedule):
            self._batch = None
            return
        n0 = self._schedule[self._bracket_pos][1][0][0]
        first = self._next_config_id
        self._batch = [(first + k, design) for k, design in enumerate(self._new_designs(n0))]
        self._next_config_id += n0

    def _new_designs(self, n: int) -> list[tuple[float, ...]]:
        """The ``n`` designs the current bracket starts with: uniform draws (subclasses may choose others)."""
        draws = self._rng.uniform(self._low, self._high, size=(n, len(self._names)))
        return [tuple(float(x) for x in row) for row in draws]

    def _from_box(self, u: np.ndarray) -> list[tuple[float, ...]]:
        """Designs (own units) of points ``u`` ``[n, dim]`` of the normalised box ``[-1, 1]^dim`` (clipped to it)."""
        low, high = np.asarray(self._low), np.asarray(self._high)
        return [tuple(float(x) for x in row) for row in low + (np.clip(u, -1.0, 1.0) + 1.0) * 0.5 * (high - low)]

    def _finish_rung(self) -> None:
        rungs = self._schedule[self._bracket_pos][1]
        if self._rung_pos + 1 == len(rungs):
            self._bracket_pos += 1
            self._start_bracket()
            return
        n_next = rungs[self._rung_pos + 1][0]
        ranked = sorted(self._batch_trial_ids, key=lambda t: (-self._scores[t], t))
        self._batch = [(self._trials[t].config_id, self._trials[t].design) for t in ranked[:n_next]]
        self._rung_pos += 1
        self._batch_trial_ids = []
        self._batch_told = 0

    def _config(self) -> dict[str, Any]:
        """What a state must match to be loaded (JSON-normalised)."""
        config = {
            "scheduler": type(self).__name__,
            "names": list(self._names),
            "low": list(self._low),
            "high": list(self._high),
            "seed": self.seed,
            "schedule": [[b, [list(nr) for nr in rungs]] for b, rungs in self._schedule],
        }
        return json.loads(json.dumps(config))

    # ------------------------------------------------------------------ state
    def state_dict(self) -> dict[str, Any]:
        """Returns the full search state as a strict-JSON-able dict.

        Scores are stored as floats, with infinities as the strings ``"-inf"``
        and ``"inf"`` (NaN never occurs: it is stored as ``-inf`` on tell).
        """
        batch = None
        if self._batch is not None:
            batch = [{"config_id": c, "design": list(d)} for c, d in self._batch]
        return {
            "version": STATE_VERSION,
            "config": self._config(),
            "rng": copy.deepcopy(self._rng.bit_generator.state),
            "next_trial_id": self._next_trial_id,
            "next_config_id": self._next_config_id,
            "bracket_pos": self._bracket_pos,
            "rung_pos": self._rung_pos,
            "batch": batch,
            "batch_trial_ids": list(self._batch_trial_ids),
            "trials": [self._trials[t].to_dict() for t in sorted(self._trials)],
            "scores": [[t, encode_score(s)] for t, s in sorted(self._scores.items())],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores a state from :meth:`state_dict` (possibly JSON round-tripped).

        Args:
            state: the dict; it must come from a scheduler built with the same
                arguments (class, space, schedule and seed).
        """
        version = state.get("version")
        if version != STATE_VERSION:
            raise ValueError(f"state version={version!r} is unsupported: expected {STATE_VERSION}")
        mine = self._config()
        theirs = state["config"]
        for key in mine:
            if theirs.get(key) != mine[key]:
                raise ValueError(
                    f"state config {key}={theirs.get(key)!r} does not match this scheduler's {key}={mine[key]!r}"
                )
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = copy.deepcopy(state["rng"])
        trials = {d["trial_id"]: Trial.from_dict(d) for d in state["trials"]}
        scores = {int(t): decode_score(s) for t, s in state["scores"]}
        batch = state["batch"]
        if batch is not None:
            batch = [(int(e["config_id"]), tuple(float(x) for x in e["design"])) for e in batch]
        batch_trial_ids = [int(t) for t in state["batch_trial_ids"]]
        if not set(scores) <= set(trials) or not set(batch_trial_ids) <= set(trials):
            raise ValueError("state is inconsistent: it scores or lists unknown trials")
        self._rng = rng
        self._trials = trials
        self._scores = scores
        self._batch = batch
        self._batch_trial_ids = batch_trial_ids
        self._batch_told = sum(t in scores for t in batch_trial_ids)
        self._next_trial_id = int(state["next_trial_id"])
        self._next_config_id = int(state["next_config_id"])
        self._bracket_pos = int(state["bracket_pos"])
        self._rung_pos = int(state["rung_pos"])
