"""Shared helpers for the scheduler tests."""

from __future__ import annotations

from dataclasses import dataclass

from ecode.schedulers import ECoDe, HyperBand, RandomSearch


@dataclass(frozen=True)
class Space:
    names: tuple[str, ...] = ("a", "b")
    low: tuple[float, ...] = (0.0, -1.0)
    high: tuple[float, ...] = (1.0, 1.0)


SPACE = Space()
KINDS = (HyperBand, ECoDe, RandomSearch)


def score_of(trial) -> float:
    """A known function of the design: best at design[0] == 0.3."""
    return -abs(trial.design[0] - 0.3)


def run(scheduler, score=score_of):
    """Asks and tells until finished; returns the asked trials in order."""
    trials = []
    while (trial := scheduler.ask()) is not None:
        trials.append(trial)
        scheduler.tell(trial, score(trial))
    return trials
