"""Co-design runs at the paper budget through the CLI (default: CartPole and Acrobot, 3 seeds x 3 schedulers).

Usage:
    python benchmarks/classic_control.py [--envs cartpole acrobot] [--seeds 0 1 2]
                                         [--schedulers random_search hyperband ecode]
                                         [--out benchmarks/results/classic_control]

Each run is ``python -m ecode.train env=<env> scheduler=<scheduler> seed=<seed>``
(paper budget 2.13M steps, defaults otherwise), one after another on this machine.
Writes ``<out>.json`` (every run's summary.json plus the command) and ``<out>.md``
(a table per env: final return mean ± std over seeds, best designs, env steps,
wall time). Runs land in ``benchmarks/runs/`` (not committed; each run starts afresh there).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ecode.envs import get_design_space

ROOT = Path(__file__).resolve().parents[1]


def run_one(env: str, scheduler: str, seed: int, extra: list[str]) -> dict:
    run_dir = ROOT / "benchmarks" / "runs" / env / scheduler / f"seed{seed}"
    shutil.rmtree(run_dir, ignore_errors=True)  # a fresh run (an existing checkpoint would be resumed)
    command = [
        sys.executable,
        "-m",
        "ecode.train",
        f"env={env}",
        f"scheduler={scheduler}",
        f"seed={seed}",
        "progress=false",
        f"hydra.run.dir={run_dir}",
        *extra,
    ]
    start = time.perf_counter()
    subprocess.run(command, cwd=ROOT, check=True)
    summary = json.loads((run_dir / "summary.json").read_text())
    summary["process_wall_time_s"] = round(time.perf_counter() - start, 2)
    summary["default_design"] = get_design_space(env).as_dict(get_design_space(env).default)
    summary["command"] = " ".join(["python", "-m", "ecode.train", *command[3:7], *extra])
    return summary


def fmt_design(design: dict) -> str:
    return ", ".join(f"{k}={v:.3f}" for k, v in design.items())


def markdown(results: list[dict], machine: str, command: str) -> str:
    envs = ", ".join(dict.fromkeys(r["env"] for r in results))
    lines = [
        f"# {envs} at the paper budget",
        "",
        f"Machine: {machine}.",
        "",
        f"Produced by `{command}`; each row is one run of the command in its `command` field of the JSON, "
        "`python -m ecode.train env=<env> scheduler=<scheduler> seed=<seed> [overrides]` "
        "(final return: 10 deterministic episodes of the best design).",
        "",
    ]
    for env in dict.fromkeys(r["env"] for r in results):
        rows = [r for r in results if r["env"] == env]
        lines += [
            f"## {env}",
            "",
            "| scheduler | seed | best design | best score | final return | env steps | budget | wall time (s) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            lines.append(
                f"| {r['scheduler']} | {r['seed']} | {fmt_design(r['best_design'])} | {r['best_score']:.1f} | "
                f"{r['final_return_mean']:.1f} ± {r['final_return_std']:.1f} | {r['env_steps']:,} | "
                f"{r['budget_steps']:,} | {r['wall_time_s']:.1f} |"
            )
        lines += [
            "",
            "| scheduler | seeds | final return mean ± std over seeds | mean wall time (s) |",
            "|---|---|---|---|",
        ]
        for scheduler in dict.fromkeys(r["scheduler"] for r in rows):
            finals = [r["final_return_mean"] for r in rows if r["scheduler"] == scheduler]
            walls = [r["wall_time_s"] for r in rows if r["scheduler"] == scheduler]
            spread = statistics.stdev(finals) if len(finals) > 1 else 0.0
            lines.append(
                f"| {scheduler} | {len(finals)} | {statistics.fmean(finals):.1f} ± {spread:.1f} | "
                f"{statistics.fmean(walls):.1f} |"
            )
        lines.append("")
        defaults = rows[0].get("default_design")
        if defaults:
            lines += [
                "| parameter | default | " + " | ".join(f"{r['scheduler']} seed {r['seed']}" for r in rows) + " |",
                "|---|---|" + "---|" * len(rows),
            ]
            for name, value in defaults.items():
                lines.append(
                    f"| {name} | {value:.3f} | " + " | ".join(f"{r['best_design'][name]:.3f}" for r in rows) + " |"
                )
            lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["cartpole", "acrobot"])
    parser.add_argument("--schedulers", nargs="+", default=["random_search", "hyperband", "ecode"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "classic_control"))
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for every run")
    args = parser.parse_args()

    machine = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.system()}, "
        f"Python {platform.python_version()}, one torch thread"
    )
    command = " ".join(["python", "benchmarks/classic_control.py", *sys.argv[1:]])
    results = []
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for env in args.envs:
        for scheduler in args.schedulers:
            for seed in args.seeds:
                results.append(run_one(env, scheduler, seed, args.overrides))
                # Write after every run, so a long benchmark keeps what finished.
                out.with_suffix(".json").write_text(
                    json.dumps({"machine": machine, "command": command, "runs": results}, indent=2) + "\n"
                )
                out.with_suffix(".md").write_text(markdown(results, machine, command) + "\n")


if __name__ == "__main__":
    main()
