"""Does the score that promotes designs rank them as their longer training does?

Usage:
    python -m benchmarks.promotion_score [--trials docs/results/table2/trials.jsonl.gz] [--runs RUN_DIR ...]
                                         [--schedulers ecode hyperband] [--fixed ROWS.jsonl ...]
                                         [--out benchmarks/results/promotion_score/table2]

HyperBand and ECoDe promote the best third of a rung's designs by their trials' scores, and the promoted designs
train again, each for η times as long. If the score measures how good a design is, a rung's order holds at the
next rung. For every promotion group (one run, one bracket, rung k to rung k+1) this pairs each promoted design's
score at rung k with its score at rung k+1, and reports, per env and scheduler, the mean Spearman rank
correlation over the groups of at least 3 designs and the share of groups of at least 2 whose rung-k leader is
also the rung-(k+1) leader. Trials come from a table's collected ``trials.jsonl.gz`` and from finished or running
run dirs (``--runs``, their ``trials.jsonl``); a run in both counts once.

A score can rank designs consistently and still not measure what the final return measures: the score comes
from the last training episodes of a stochastic policy, the final return from deterministic episodes. With
``--fixed`` (rows of ``benchmarks.sample_efficiency``, each a fixed design trained alone with its training score
and its deterministic returns) it also gives, per env, the Spearman ρ of the training score against the mean
deterministic return over those rows.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import sys
from collections import defaultdict
from pathlib import Path

from omegaconf import OmegaConf
from scipy.stats import spearmanr

from benchmarks import write_result
from benchmarks.final_policy import load_trials
from benchmarks.sample_efficiency import load_rows
from ecode.rundata import JOURNAL_FILE, read_trials

ROOT = Path(__file__).resolve().parents[1]
MIN_RHO_GROUP = 3  # a rank correlation of two points is always ±1


def run_dir_trials(run_dir: Path) -> tuple[tuple, list[dict]]:
    """One run dir's key (env, scheduler, seed), from the config Hydra saved there, and its trials so far."""
    config = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    trials = read_trials(run_dir)
    return (config.env.name, config.scheduler.name, int(config.seed)), trials


def promotion_groups(trials: list[dict]) -> list[list[tuple[float, float]]]:
    """(score at rung k, score at rung k+1) of each design promoted from rung k, one list per (bracket, k)."""
    scores: dict[tuple[int, int], dict[int, float]] = defaultdict(dict)
    for t in trials:
        if not t["failed"]:
            scores[(t["bracket"], t["rung"])][t["config_id"]] = t["score"]
    groups = []
    for (bracket, rung), here in sorted(scores.items()):
        nxt = scores.get((bracket, rung + 1), {})
        pairs = [(here[c], nxt[c]) for c in here if c in nxt]
        if len(pairs) >= 2:
            groups.append(pairs)
    return groups


def leader_kept(pairs: list[tuple[float, float]]) -> bool:
    """Whether the design that scored highest at rung k also scores highest at rung k+1."""
    return max(range(len(pairs)), key=lambda i: pairs[i][0]) == max(range(len(pairs)), key=lambda i: pairs[i][1])


def summarize(runs: dict[tuple, list[dict]]) -> list[dict]:
    """One row per (env, scheduler): runs, groups, mean Spearman ρ over groups of ≥ 3, share of leaders kept."""
    by_method: dict[tuple[str, str], list[list[dict]]] = defaultdict(list)
    for key, trials in runs.items():
        by_method[(key[0], key[1])].append(trials)
    rows = []
    for (env, scheduler), method_runs in sorted(by_method.items()):
        groups = [g for trials in method_runs for g in promotion_groups(trials)]
        rhos = [float(spearmanr(*zip(*g)).statistic) for g in groups if len(g) >= MIN_RHO_GROUP]
        rows.append(
            {
                "env": env,
                "scheduler": scheduler,
                "runs": len(method_runs),
                "groups": len(groups),
                "rho_groups": len(rhos),
                "mean_rho": statistics.fmean(rhos) if rhos else None,
                "leader_kept": sum(map(leader_kept, groups)) / len(groups) if groups else None,
            }
        )
    return rows


def fixed_design_rows(paths: list[Path]) -> list[dict]:
    """Per env, over the rows of fixed-design runs: how many, and the Spearman ρ of the training score against
    the mean deterministic return."""
    by_env: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for row in (row for path in paths for row in load_rows(path)):
        if row.get("train_score") is not None:
            by_env[row["env"]].append((row["train_score"], statistics.fmean(row["returns"])))
    return [
        {"env": env, "runs": len(pairs), "rho": float(spearmanr(*zip(*pairs)).statistic)}
        for env, pairs in sorted(by_env.items())
        if len(pairs) >= MIN_RHO_GROUP
    ]


def to_markdown(rows: list[dict], fixed: list[dict], command: str) -> str:
    lines = [
        "# The promotion score: does a rung's order hold at the next rung?",
        "",
        "For each promotion group (one run, one bracket, the designs promoted from rung k to rung k+1), the "
        "designs' scores at rung k against their scores at rung k+1: the mean Spearman ρ over groups of at least "
        f"{MIN_RHO_GROUP} designs, and the share of groups whose rung-k leader also leads at rung k+1.",
        "",
        f"Command: `{command}`",
        "",
        "| env | scheduler | runs | groups | groups of ≥ 3 | mean Spearman ρ | leader kept |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rho = "–" if r["mean_rho"] is None else f"{r['mean_rho']:.2f}"
        kept = "–" if r["leader_kept"] is None else f"{r['leader_kept']:.0%}"
        lines.append(
            f"| {r['env']} | {r['scheduler']} | {r['runs']} | {r['groups']} | {r['rho_groups']} | {rho} | {kept} |"
        )
    if fixed:
        lines += [
            "",
            "Fixed designs trained alone (`--fixed`): the training score against the mean deterministic return.",
            "",
            "| env | runs | Spearman ρ |",
            "|---|---|---|",
            *(f"| {f['env']} | {f['runs']} | {f['rho']:.2f} |" for f in fixed),
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", nargs="*", default=[str(ROOT / "docs" / "results" / "table2" / "trials.jsonl.gz")])
    parser.add_argument("--runs", nargs="*", default=[], help="run dirs, finished or running")
    parser.add_argument("--schedulers", nargs="+", default=["ecode", "hyperband"])
    parser.add_argument("--fixed", nargs="*", default=[], help="benchmarks.sample_efficiency rows (.jsonl)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "promotion_score" / "table2"))
    args = parser.parse_args(argv)
    runs: dict[tuple, list[dict]] = {}
    for path in args.trials:
        runs.update({key[:3]: trials for key, trials in load_trials(Path(path)).items()})
    for run_dir in map(Path, args.runs):
        if not (run_dir / JOURNAL_FILE).exists() or not (run_dir / ".hydra" / "config.yaml").exists():
            parser.error(f"--runs {run_dir}: not a run dir (it needs trials.jsonl and .hydra/config.yaml)")
        key, trials = run_dir_trials(run_dir)
        runs[key] = trials
    runs = {key: trials for key, trials in runs.items() if key[1] in args.schedulers}
    rows = summarize(runs)
    fixed = fixed_design_rows([Path(p) for p in args.fixed])
    command = shlex.join(["python", "-m", "benchmarks.promotion_score", *(sys.argv[1:] if argv is None else argv)])
    text = to_markdown(rows, fixed, command)
    write_result(args.out, text, {"command": command, "rows": rows, "fixed": fixed})
    print(text)


if __name__ == "__main__":
    main()
