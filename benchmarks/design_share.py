"""How many of a run's env steps trained the shared UPN on designs near the design it ends with?

Usage:
    python -m benchmarks.design_share [--table docs/results/table2] [--envs humanoid]
                                      [--schedulers ecode transform2act] [--radii 0 0.05 0.1 0.25]
                                      [--out benchmarks/results/design_share/humanoid]

A shared UPN learns a design from every trial on it and, through θ in its input, from trials on designs near it.
For each collected run of a table (its ``runs.jsonl`` and ``trials.jsonl.gz``) this gives the share of the run's
env steps spent on designs within each radius of the run's best design, the radius being the largest gap over
the design's parameters as a fraction of that parameter's range (0: the best design itself), beside the run's
final return. HyperBand-style searches split the budget between designs; a design-distribution search narrows
its designs around the one it ends with.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import sys
from pathlib import Path

from benchmarks import write_result
from ecode.envs import get_design_space
from ecode.rundata import holds_data, load_data

ROOT = Path(__file__).resolve().parents[1]
GAP_TOLERANCE = 1e-12  # a gap that equals a radius up to float round-off counts as within it


def design_gap(design: dict[str, float], best: dict[str, float], ranges: dict[str, float]) -> float:
    """The largest gap between two designs over their parameters, each as a fraction of its parameter's range."""
    return max(abs(design[name] - best[name]) / ranges[name] for name in best)


def step_shares(trials: list[dict], best: dict[str, float], ranges: dict[str, float], radii: list[float]) -> list:
    """The share of the trials' env steps on designs within each radius of ``best``."""
    total = sum(t["steps"] for t in trials)
    gaps = [(design_gap(t["design"], best, ranges), t["steps"]) for t in trials]
    return [sum(steps for gap, steps in gaps if gap <= radius + GAP_TOLERANCE) / total for radius in radii]


def run_rows(table: Path, envs: list[str], schedulers: list[str], radii: list[float]) -> list[dict]:
    """One row per collected run of the envs and schedulers: its seed, final return and step shares."""
    rows = []
    for run, trials in load_data(table):
        if run["env"] not in envs or run["scheduler"] not in schedulers or not trials:
            continue
        ranges = {p.name: p.high - p.low for p in get_design_space(run["env"])}
        rows.append(
            {
                "env": run["env"],
                "scheduler": run["scheduler"],
                "seed": run["seed"],
                "final_return": run["final_return_mean"],
                "env_steps": sum(t["steps"] for t in trials),
                "shares": step_shares(trials, run["best_design"], ranges, radii),
            }
        )
    return sorted(rows, key=lambda r: (r["env"], schedulers.index(r["scheduler"]), r["seed"]))


def method_means(rows: list[dict]) -> list[dict]:
    """Per (env, scheduler): runs, mean final return and mean share at each radius."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["env"], row["scheduler"]), []).append(row)
    return [
        {
            "env": env,
            "scheduler": scheduler,
            "runs": len(group),
            "final_return": statistics.fmean(r["final_return"] for r in group),
            "shares": [statistics.fmean(col) for col in zip(*(r["shares"] for r in group))],
        }
        for (env, scheduler), group in groups.items()
    ]


def to_markdown(rows: list[dict], means: list[dict], radii: list[float], command: str) -> str:
    head = " | ".join(f"within {r:g}" for r in radii)
    lines = [
        "# The env steps on designs near the best design",
        "",
        "The share of each run's env steps spent on designs within a radius of its best design: the largest gap "
        "over the parameters, as a fraction of each parameter's range (0: the best design itself).",
        "",
        f"Command: `{command}`",
        "",
        f"| env | scheduler | seed | final return | env steps | {head} |",
        "|---|---|---|---|---|" + "---|" * len(radii),
    ]
    for r in rows:
        shares = " | ".join(f"{s:.1%}" for s in r["shares"])
        lines.append(
            f"| {r['env']} | {r['scheduler']} | {r['seed']} | {r['final_return']:.1f} | {r['env_steps']:,} | {shares} |"
        )
    lines += [
        "",
        "Means over seeds:",
        "",
        f"| env | scheduler | runs | final return | {head} |",
        "|---|---|---|---|" + "---|" * len(radii),
    ]
    for m in means:
        shares = " | ".join(f"{s:.1%}" for s in m["shares"])
        lines.append(f"| {m['env']} | {m['scheduler']} | {m['runs']} | {m['final_return']:.1f} | {shares} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--table", default=str(ROOT / "docs" / "results" / "table2"), help="a collected table")
    parser.add_argument("--envs", nargs="+", default=["humanoid"])
    parser.add_argument("--schedulers", nargs="+", default=["ecode", "transform2act"])
    parser.add_argument("--radii", nargs="+", type=float, default=[0.0, 0.05, 0.1, 0.25])
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "design_share" / "humanoid"))
    args = parser.parse_args(argv)
    if any(not 0 <= r <= 1 for r in args.radii):
        parser.error(f"--radii {args.radii}: each must be in [0, 1], a fraction of a parameter's range")
    if not holds_data(args.table):
        parser.error(f"--table {args.table}: no collected run data there (it needs runs.jsonl)")
    rows = run_rows(Path(args.table), args.envs, args.schedulers, args.radii)
    if not rows:
        parser.error(f"--table {args.table}: no collected run of envs {args.envs} and schedulers {args.schedulers}")
    means = method_means(rows)
    command = shlex.join(["python", "-m", "benchmarks.design_share", *(sys.argv[1:] if argv is None else argv)])
    text = to_markdown(rows, means, args.radii, command)
    write_result(args.out, text, {"command": command, "radii": args.radii, "rows": rows, "means": means})
    print(text)


if __name__ == "__main__":
    main()
