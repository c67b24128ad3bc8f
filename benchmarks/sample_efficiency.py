"""Learning per env step: ecode's PPO against Stable-Baselines3's PPO on fixed designs.

Usage:
    python -m benchmarks.sample_efficiency [--envs hopper walker2d humanoid] [--steps 200000] [--seeds 0 1 2]
        [--settings JSON ...] [--no-sb3] [--episodes 10] [--nthread 1] [--out benchmarks/results/sample_efficiency]

The co-design budget is counted in env steps, so what a PPO learns per step decides every number of a search.
For each env and seed this trains the env's default design (the unmodified gymnasium v5 body) for ``--steps``
env steps, once with ``PPOTrainer`` per setting and once with SB3's ``PPO("MlpPolicy")`` at its own defaults
(one env, 2048-step rollouts, minibatch 64, 10 epochs, 2x64 tanh, a state-independent Gaussian), then plays
``--episodes`` deterministic episodes of each policy. A setting is a JSON object of ``PPOConfig`` fields laid
over the env's defaults (what ``python -m ecode.train env=<env>`` runs); ``{}`` is the defaults themselves, and
an optional ``"label"`` names it, and an optional ``"design"`` (parameter name to value, in the parameters' own
units) replaces those parameters of the default design, so that a found design can be trained alone. ecode
trains the whole budget as one trial, as a fixed-design run would.

Each finished (env, setting, seed) is appended to ``<out>.jsonl`` at once and skipped when the command runs
again, so a run that is cut off resumes; ``<out>.md`` is rewritten from all rows after each one. Wall times
are those of whatever else shared the machine; the steps/s that the speed claims use come from
``benchmarks/sb3_ratio.py``, timed in alternation.

Needs the ``bench`` extra (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib.util
import json
import platform
import shlex
import statistics
import sys
import time
from pathlib import Path

import torch

from benchmarks.throughput import GYM_IDS, ROOT, default_settings
from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer

DEFAULT_ENVS = ("hopper", "walker2d", "humanoid")


def label_of(setting: dict) -> str:
    """A setting's name: its ``label``, else its fields as ``key=value`` (``defaults`` for none)."""
    if "label" in setting:
        return str(setting["label"])
    return " ".join(f"{k}={v}" for k, v in setting.items()) or "defaults"


def design_of(env: str, overrides: dict[str, float]) -> tuple[float, ...]:
    """The default design of ``env`` with the parameters named in ``overrides`` replaced; raises ValueError naming
    an unknown parameter."""
    space = get_design_space(env)
    unknown = sorted(set(overrides) - set(space.names))
    if unknown:
        raise ValueError(f"design parameter {unknown[0]!r} is not one of {env}'s: {', '.join(space.names)}")
    design = tuple(float(overrides.get(name, value)) for name, value in zip(space.names, space.default))
    space.validate(design)
    return design


def ecode_run(env: str, setting: dict, seed: int, steps: int, episodes: int, nthread: int) -> dict:
    """Train a design of ``env`` (the default, or the setting's ``design``) for ``steps`` with ``PPOTrainer``;
    return its deterministic return."""
    base, kwargs = default_settings(env)
    if "nthread" in kwargs:
        kwargs["nthread"] = nthread
    fields = {k: v for k, v in setting.items() if k not in ("label", "design")}
    cfg = dataclasses.replace(base, **fields)
    design = design_of(env, setting.get("design", {}))
    trainer = PPOTrainer(functools.partial(make_env, env, **kwargs), cfg, seed=seed)
    torch.manual_seed(seed)
    try:
        start = time.perf_counter()
        result = trainer.train(design, steps)
        wall = time.perf_counter() - start
        returns = trainer.evaluate(design, episodes=episodes)
    finally:
        trainer.close()
    return {"steps": result.steps, "wall_s": wall, "train_score": result.score, "returns": returns}


def sb3_run(env: str, seed: int, steps: int, episodes: int) -> dict:
    """Train SB3's PPO at its defaults on the gymnasium env for ``steps``; return its deterministic return."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    model = PPO("MlpPolicy", gym.make(GYM_IDS[env]), seed=seed, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - start
    eval_env = gym.make(GYM_IDS[env])
    eval_env.reset(seed=10_000 + seed)
    returns, _ = evaluate_policy(
        model, eval_env, n_eval_episodes=episodes, deterministic=True, return_episode_rewards=True
    )
    return {
        "steps": int(model.num_timesteps),
        "wall_s": wall,
        "train_score": None,
        "returns": [float(r) for r in returns],
    }


def load_rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def summarize(rows: list[dict]) -> list[dict]:
    """One line per (env, method): mean and standard error over seeds of each seed's mean return, and its
    ratio to SB3's mean on the same env."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["env"], row["method"]), []).append(row)
    table = []
    for (env, method), runs in groups.items():
        means = [statistics.fmean(r["returns"]) for r in sorted(runs, key=lambda r: r["seed"])]
        sem = statistics.stdev(means) / len(means) ** 0.5 if len(means) > 1 else float("nan")
        rate = sum(r["steps"] for r in runs) / sum(r["wall_s"] for r in runs)
        table.append(
            {
                "env": env,
                "method": method,
                "seeds": [r["seed"] for r in runs],
                "per_seed": means,
                "mean": statistics.fmean(means),
                "sem": sem,
                "steps_per_s": rate,
            }
        )
    for line in table:
        sb3 = next((t for t in table if t["env"] == line["env"] and t["method"] == "sb3"), None)
        line["vs_sb3"] = line["mean"] / sb3["mean"] if sb3 and sb3["mean"] > 0 else None
    return sorted(table, key=lambda t: (t["env"], t["method"] != "sb3", t["method"]))


def commands_of(rows: list[dict], command: str) -> list[str]:
    """The commands that made ``rows``, in order of first appearance; a row that names none is ``command``'s."""
    return list(dict.fromkeys(r.get("command", command) for r in rows))


def legend_of(methods: set[str]) -> list[str]:
    """What the report's row names mean, for the names it has: ``defaults``, and ``A + k=v`` (a field changed
    over the setting labelled ``A`` while that setting was the env's defaults, so ``--settings '{"k": v}'``)."""
    lines = []
    if "defaults" in methods:
        lines.append("`defaults` are the env's defaults (what `python -m ecode.train env=<env>` runs).")
    if any(" + " in m for m in methods):
        lines.append(
            "A row `A + k=v` changes field `k` over setting `A`, run as `--settings '{\"k\": v}'` while `A` was "
            "the env's defaults."
        )
    return [" ".join(lines), ""] if lines else []


def to_markdown(table: list[dict], steps: int, episodes: int, commands: list[str]) -> str:
    lines = [
        "# Learning per env step: ecode PPO against SB3 PPO on fixed designs",
        "",
        "Each run trains one design (the env's default unless its method names another) "
        f"for {steps:,} env steps, then plays {episodes} deterministic episodes; a seed's number is the mean of "
        "those. Mean ± standard error over seeds, and the ratio to SB3's mean on the same env. Steps/s are "
        "wall-clock rates under whatever shared the machine (not a speed claim).",
        "",
        "Commands (each row came from one of them; run again, a command skips the rows it has made):",
        "",
        *(f"- `{command}`" for command in commands),
        "",
        *legend_of({t["method"] for t in table}),
        f"Machine: {platform.machine()}, {platform.processor() or 'unknown CPU'}, torch {torch.__version__}.",
        "",
        "| env | method | seeds | return per seed | mean ± s.e. | vs SB3 | steps/s |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in table:
        per_seed = ", ".join(f"{m:.1f}" for m in t["per_seed"])
        ratio = f"{t['vs_sb3']:.2f}" if t["vs_sb3"] is not None else "–"
        mean = f"{t['mean']:.1f} ± {t['sem']:.1f}" if len(t["seeds"]) > 1 else f"{t['mean']:.1f}"  # one seed: no s.e.
        lines.append(
            f"| {t['env']} | {t['method']} | {len(t['seeds'])} | {per_seed} | {mean} | {ratio} | "
            f"{t['steps_per_s']:,.0f} |"
        )
    return "\n".join(lines) + "\n"


def write_report(jsonl: Path, steps: int, episodes: int, command: str) -> None:
    """Rewrite the markdown beside ``jsonl`` from all its rows at ``steps``."""
    rows = [r for r in load_rows(jsonl) if r["budget"] == steps]
    if rows:
        jsonl.with_suffix(".md").write_text(to_markdown(summarize(rows), steps, episodes, commands_of(rows, command)))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=list(DEFAULT_ENVS), choices=sorted(GYM_IDS))
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--settings",
        nargs="+",
        type=json.loads,
        default=[{}],
        help="PPOConfig fields over the env's defaults, one JSON object per setting",
    )
    parser.add_argument("--no-sb3", action="store_true", help="skip the SB3 runs")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--nthread", type=int, default=1, help="physics threads of the batched backend")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sample_efficiency"))
    args = parser.parse_args(argv)
    if not args.no_sb3 and importlib.util.find_spec("stable_baselines3") is None:
        parser.error("stable-baselines3 is not installed: pip install -e '.[bench]' (or pass --no-sb3)")
    torch.set_num_threads(1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    jsonl = out.with_suffix(".jsonl")
    command = shlex.join(["python", "-m", "benchmarks.sample_efficiency", *(sys.argv[1:] if argv is None else argv)])
    for env in args.envs:  # a bad design fails here, before hours of the other runs
        for setting in args.settings:
            try:
                design_of(env, setting.get("design", {}))
            except ValueError as error:
                parser.error(f"--settings {label_of(setting)!r}: {error}")
    methods = [(label_of(s), s) for s in args.settings] + ([] if args.no_sb3 else [("sb3", None)])
    for seed in args.seeds:
        for env in args.envs:
            for method, setting in methods:
                done = {(r["env"], r["method"], r["seed"], r["budget"]) for r in load_rows(jsonl)}
                if (env, method, seed, args.steps) in done:
                    continue
                run = (
                    sb3_run(env, seed, args.steps, args.episodes)
                    if setting is None
                    else ecode_run(env, setting, seed, args.steps, args.episodes, args.nthread)
                )
                row = {"env": env, "method": method, "seed": seed, "budget": args.steps, "command": command, **run}
                with jsonl.open("a") as f:
                    f.write(json.dumps(row) + "\n")
                print(
                    f"{env} {method} seed {seed}: {statistics.fmean(run['returns']):.1f} ({run['wall_s']:.0f} s)",
                    flush=True,
                )
                write_report(jsonl, args.steps, args.episodes, command)
    write_report(jsonl, args.steps, args.episodes, command)


if __name__ == "__main__":
    main()
