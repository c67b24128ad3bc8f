"""ecode's particle swarm against pyswarms' ``GlobalBestPSO``, Coadaptation's own optimiser, on a run's critic.

Usage:
    python -m benchmarks.coadaptation_swarm --runs RUN_DIR ... [--seeds 5]
        [--out benchmarks/results/coadaptation_swarm/walker2d]

Coadaptation (Luck et al., 2020) picks every other design by maximising the learned critic over the design box
with pyswarms' ``GlobalBestPSO`` (700 particles, 250 iterations, ``w=0.9, c1=0.5, c2=0.3``). ecode's
``particle_swarm`` has the same size and weights but its own start and bounds: velocities uniform in ±0.2 of
the normalised box and positions clipped to it, where pyswarms starts velocities uniform in [0, 1) and wraps a
position that leaves the box back in from the other side (its default ``bh_strategy="periodic"``).

For each finished run with a shared UPN (``--runs``: a Coadaptation run, or any run with
``policy_mode=shared``, with ``policy.pt`` and ``trials.jsonl``) this loads the shared critic as the run ended,
takes the start states of the design it trained last, as Coadaptation's scheduler does, and runs
both swarms on the same objective (the critic's value averaged over 32 start states, in the normalised box
``[-1, 1]^dim``) from ``--seeds`` seeds each. It reports the best value each found, how far apart the found
designs are and how many of their coordinates lie on the box's boundary. Needs pyswarms
(``pip install -e ".[bench]"``). Writes ``<out>.json`` and ``<out>.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import shlex
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from benchmarks import write_result
from benchmarks.throughput import ROOT
from ecode.report import mean_se
from ecode.rundata import JOURNAL_FILE, read_trials
from ecode.runner import build
from ecode.schedulers import particle_swarm

#: Coadaptation's swarm (``DO/pso_batch.py``): size, steps and weights, the same for both swarms
PARTICLES, ITERATIONS = 700, 250
WEIGHTS = {"w": 0.9, "c1": 0.5, "c2": 0.3}
#: a coordinate this close to ±1 counts as on the box's boundary
EDGE = 0.999

Objective = Callable[[np.ndarray], np.ndarray]


def critic_objective(run_dir: Path) -> tuple[Objective, int, dict]:
    """The run's final shared critic as a batch objective on the normalised box, its dimension, and context."""
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    cfg.ppo.compile = False  # values only: no update runs, so compiling it would only cost time
    cfg.env.nthread = 1
    space, _, trainer, _ = build(cfg)
    weights = torch.load(run_dir / "policy.pt", weights_only=False)["policies"]["shared"]
    policy = trainer.policy()
    policy.actor.load_state_dict(weights["actor"])
    policy.critic.load_state_dict(weights["critic"])
    trials = read_trials(run_dir)
    start = tuple(trials[-1]["design"][name] for name in space.names)  # the design trained last

    def objective(u: np.ndarray) -> np.ndarray:
        designs = space.denormalize(np.clip(u, -1.0, 1.0)).tolist()
        return np.asarray(trainer.design_values(designs, start), dtype=float)

    context = {"run": str(run_dir), "env": cfg.env.name, "trials": len(trials), "start_design": list(start)}
    context["start_value"] = float(objective(space.normalize([start]).numpy())[0])
    return objective, space.dim, context


def run_dir_problem(run_dir: Path) -> str | None:
    """Why ``run_dir`` is not a finished run with a shared UPN, or None if it is."""
    needed = [".hydra/config.yaml", JOURNAL_FILE, "policy.pt"]
    missing = [name for name in needed if not (run_dir / name).exists()]
    if missing:
        return f"not a finished run dir (it lacks {', '.join(missing)})"
    if "shared" not in torch.load(run_dir / "policy.pt", weights_only=False)["policies"]:
        return "its policy.pt has no shared UPN (policy_mode=shared)"
    return None


def ecode_swarm(objective: Objective, dim: int, seed: int) -> np.ndarray:
    """ecode's ``particle_swarm`` at Coadaptation's size and weights."""
    return particle_swarm(
        objective,
        dim,
        np.random.default_rng(seed),
        PARTICLES,
        ITERATIONS,
        inertia=WEIGHTS["w"],
        cognitive=WEIGHTS["c1"],
        social=WEIGHTS["c2"],
    )


@contextlib.contextmanager
def _no_pyswarms_log_file():
    """pyswarms configures logging on import and on each optimiser, by default with a file ``report.log`` in the
    working directory; its ``LOG_CFG`` variable names a logging config instead, here an empty one."""
    saved = os.environ.get("LOG_CFG")
    with tempfile.TemporaryDirectory() as folder:
        config = Path(folder) / "logging.yaml"
        config.write_text("version: 1\ndisable_existing_loggers: false\n")
        os.environ["LOG_CFG"] = str(config)
        try:
            yield
        finally:
            if saved is None:
                os.environ.pop("LOG_CFG", None)
            else:
                os.environ["LOG_CFG"] = saved


def pyswarms_swarm(objective: Objective, dim: int, seed: int) -> np.ndarray:
    """pyswarms' ``GlobalBestPSO`` as Coadaptation calls it, on the normalised box (it draws from numpy's global
    generator, which is seeded here and put back after)."""
    saved = np.random.get_state()
    np.random.seed(seed)
    with _no_pyswarms_log_file():
        import pyswarms

        bounds = (-np.ones(dim), np.ones(dim))
        try:
            optimizer = pyswarms.single.GlobalBestPSO(
                n_particles=PARTICLES, dimensions=dim, options=WEIGHTS, bounds=bounds
            )
            _, position = optimizer.optimize(lambda x: -objective(x), iters=ITERATIONS, verbose=False)
        finally:
            np.random.set_state(saved)
    return np.asarray(position, dtype=float)


SWARMS = {"ecode": ecode_swarm, "pyswarms": pyswarms_swarm}


def measure_run(run_dir: Path, seeds: int) -> dict:
    """Both swarms from ``seeds`` seeds each on one run's critic: found designs, their values, wall times."""
    objective, dim, context = critic_objective(run_dir)
    found: dict[str, list[dict]] = {name: [] for name in SWARMS}
    for seed in range(seeds):
        for name, swarm in SWARMS.items():
            start = time.perf_counter()
            design = swarm(objective, dim, seed)
            found[name].append(
                {
                    "seed": seed,
                    "design": design.tolist(),
                    "value": float(objective(design[None])[0]),
                    "wall_time_s": round(time.perf_counter() - start, 2),
                }
            )
        print(run_dir.name, seed, {n: round(f[-1]["value"], 4) for n, f in found.items()}, flush=True)
    return {**context, "dim": dim, "found": found}


def _distance(a: list[float], b: list[float]) -> float:
    """Largest coordinate difference of two points of the normalised box."""
    return float(np.abs(np.asarray(a) - np.asarray(b)).max())


def summarize(run: dict) -> dict:
    """Per swarm: mean ± SE of the best value, the share of coordinates on the boundary, the spread of designs
    over seeds; and the mean distance between the two swarms' designs of the same seed."""
    rows = {}
    for name, found in run["found"].items():
        designs = [f["design"] for f in found]
        coordinates = np.abs(np.asarray(designs)).ravel()
        rows[name] = {
            "value": mean_se([f["value"] for f in found]),
            "on_boundary": float((coordinates > EDGE).mean()),
            "spread": max(_distance(a, b) for a in designs for b in designs),
            "wall_time_s": statistics.mean(f["wall_time_s"] for f in found),
        }
    pairs = zip(run["found"]["ecode"], run["found"]["pyswarms"], strict=True)
    between = statistics.mean(_distance(a["design"], b["design"]) for a, b in pairs)
    return {"swarms": rows, "between": between, "start_value": run["start_value"]}


def to_markdown(runs: list[dict], seeds: int, command: str) -> str:
    lines = [
        "# ecode's particle swarm against pyswarms' GlobalBestPSO on Coadaptation's critic",
        "",
        f"Produced by `{command}`. Both swarms: {PARTICLES} particles, {ITERATIONS} iterations, "
        f"w {WEIGHTS['w']}, c1 {WEIGHTS['c1']}, c2 {WEIGHTS['c2']}, on the normalised box; {seeds} seeds each. "
        "Value: the run's final critic, averaged over 32 start states of the design it trained last (PPO's "
        "units, the reward scale applied), mean ± standard error over seeds. On boundary: the share of the "
        "found designs' coordinates within 0.001 of ±1. Spread: the largest coordinate difference between two "
        "seeds' designs of one swarm; between: the mean largest coordinate difference between the two swarms' "
        "designs of the same seed (the box is 2 wide).",
        "",
        "| run | start design's value | swarm | best value found | on boundary | spread | between | s per swarm |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        summary = summarize(run)
        for name, row in summary["swarms"].items():
            mean, se = row["value"]
            lines.append(
                f"| {Path(run['run']).name} | {summary['start_value']:.4f} | {name} | {mean:.4f} ± {se:.4f} | "
                f"{row['on_boundary']:.0%} | {row['spread']:.3f} | {summary['between']:.3f} | "
                f"{row['wall_time_s']:.1f} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="finished run dirs with a shared UPN")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "coadaptation_swarm" / "walker2d"))
    args = parser.parse_args(argv)
    if importlib.util.find_spec("pyswarms") is None:
        parser.error("pyswarms is not installed: pip install -e '.[bench]'")
    for run in args.runs:
        if (problem := run_dir_problem(Path(run))) is not None:
            parser.error(f"--runs {run}: {problem}")
    torch.set_num_threads(1)
    command = shlex.join(["python", "-m", "benchmarks.coadaptation_swarm", *(sys.argv[1:] if argv is None else argv)])
    runs = [measure_run(Path(run), args.seeds) for run in args.runs]
    write_result(args.out, to_markdown(runs, args.seeds, command), {"command": command, "runs": runs})


if __name__ == "__main__":
    main()
