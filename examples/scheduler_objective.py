"""Use an ecode scheduler on your own objective, no RL: ask for a design and a resource, tell the score.

The resource is a fidelity: here, how many noisy samples of a function the
evaluation may average (more resource, less noise), as HyperBand expects.

    python examples/scheduler_objective.py [--scheduler ecode|hyperband|random_search] [--max-resource 27]
"""

from __future__ import annotations

import argparse
import math
import random

from ecode.envs import DesignSpace
from ecode.schedulers import ECoDe, HyperBand, RandomSearch

SCHEDULERS = {"ecode": ECoDe, "hyperband": HyperBand, "random_search": RandomSearch}


def objective(design: tuple[float, ...], resource: int, rng: random.Random) -> float:
    """A bumpy 2-d function (maximum 0 at x=0.7, y=-0.3), averaged over ``resource`` noisy samples."""
    x, y = design
    value = -((x - 0.7) ** 2 + (y + 0.3) ** 2) + 0.05 * math.cos(8 * x)
    return sum(value + rng.gauss(0, 0.3) for _ in range(resource)) / resource


def main(argv=None) -> tuple[tuple[float, ...], float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scheduler", choices=sorted(SCHEDULERS), default="ecode")
    parser.add_argument("--max-resource", type=int, default=27)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    space = DesignSpace.from_dict({"x": {"low": -2, "high": 2}, "y": {"low": -2, "high": 2}}, name="bumps")
    scheduler = SCHEDULERS[args.scheduler](space, max_resource=args.max_resource, eta=3, seed=args.seed)
    rng = random.Random(args.seed)
    while (trial := scheduler.ask()) is not None:
        scheduler.tell(trial, objective(trial.design, trial.resource, rng))
    best, score = scheduler.best()
    print(
        f"{args.scheduler}: best design {space.as_dict(best.design)} scored {score:.3f} "
        f"after {len(scheduler.results)} trials"
    )
    return best.design, score


if __name__ == "__main__":
    main()
