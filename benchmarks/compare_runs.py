"""Compare two sets of runs of one env and scheduler that differ in one setting (say ``ppo.overlap``).

Usage:
    python benchmarks/compare_runs.py A_DIR B_DIR --labels "ppo.overlap=false" "ppo.overlap=true"
                                      [--env hopper] [--scheduler ecode] [--seeds 0 1]
                                      [--out benchmarks/results/hopper_overlap.md]

Reads the runs' ``summary.json`` (as ``python -m ecode.report`` does) and writes, seed by seed and as mean ± SE,
the final return, the best training score and the search wall time of each set, with Welch's two-sided p-value for
the difference in final return. ``--seeds`` keeps only those seeds of both sets (say, the seeds both ran).
``ecode.report`` cannot tell the two sets apart: it groups by env, scheduler and budget.
"""

from __future__ import annotations

import argparse
import sys

from ecode.report import Run, find_runs, mean_se, welch_p_value, write_markdown


def select(runs: list[Run], env: str | None, scheduler: str | None) -> dict[int, Run]:
    """The runs of ``env`` and ``scheduler`` (any, if None) by seed; one env, scheduler and budget only."""
    chosen = [r for r in runs if (env is None or r.key[0] == env) and (scheduler is None or r.key[1] == scheduler)]
    keys = {r.key for r in chosen}
    if len(keys) != 1:
        raise ValueError(
            f"expected runs of one env, scheduler and budget, found {sorted(keys) or 'none'}: "
            "narrow them with --env and --scheduler"
        )
    return {int(r.summary["seed"]): r for r in chosen}


def compare(a: dict[int, Run], b: dict[int, Run], labels: tuple[str, str]) -> str:
    """The markdown comparison of two run sets (seed -> run)."""
    env, scheduler, budget = next(iter(a.values())).key
    fields = (
        ("final return", "final_return_mean", "{:.1f}"),
        ("best training score", "best_score", "{:.1f}"),
        ("search wall time (s)", "search_wall_time_s", "{:.0f}"),
    )
    head = " | ".join(f"{name}, {label}" for name, _, _ in fields for label in labels)
    lines = [
        f"# {env} {scheduler}: {labels[0]} against {labels[1]}",
        "",
        f"Budget {budget:,} env steps; seeds {sorted(a)} and {sorted(b)}.",
        "",
        f"| seed | {head} |",
        "|---|" + "---|" * (2 * len(fields)),
    ]

    def cell(run: Run | None, key: str, fmt: str) -> str:
        value = None if run is None else run.summary.get(key)
        return "–" if value is None else fmt.format(value)

    for seed in sorted(set(a) | set(b)):
        cells = [cell(side.get(seed), key, fmt) for _, key, fmt in fields for side in (a, b)]
        lines.append(f"| {seed} | {' | '.join(cells)} |")
    summary = []
    for _, key, _ in fields:
        for side in (a, b):
            values = [r.summary[key] for r in side.values() if r.summary.get(key) is not None]
            summary.append("{:.1f} ± {:.1f}".format(*mean_se(values)) if values else "–")
    lines.append(f"| mean ± SE | {' | '.join(summary)} |")
    finals = [
        [r.summary["final_return_mean"] for r in side.values() if r.summary.get("final_return_mean") is not None]
        for side in (a, b)
    ]
    p = welch_p_value(*finals)
    lines += [
        "",
        f"Final return, Welch's two-sided t-test: p = {p:.3g}."
        if p is not None
        else "Final return: too few seeds for a t-test.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("a", help="run or sweep directory of the first set")
    parser.add_argument("b", help="run or sweep directory of the second set")
    parser.add_argument("--labels", nargs=2, default=("A", "B"), help="what tells the two sets apart")
    parser.add_argument("--env")
    parser.add_argument("--scheduler")
    parser.add_argument("--seeds", nargs="+", type=int, help="compare only these seeds (default: every seed found)")
    parser.add_argument("--out", help="write the markdown here (default: print it)")
    args = parser.parse_args(argv)
    try:
        a, b = (select(find_runs([d]), args.env, args.scheduler) for d in (args.a, args.b))
        if args.seeds:
            for label, side, d in zip(args.labels, (a, b), (args.a, args.b)):
                if missing := sorted(set(args.seeds) - set(side)):
                    raise ValueError(
                        f"--seeds {' '.join(map(str, missing))}: no such run in {d} "
                        f"({label}; it has seeds {sorted(side)})"
                    )
            a, b = ({seed: side[seed] for seed in args.seeds} for side in (a, b))
        if next(iter(a.values())).key != next(iter(b.values())).key:
            raise ValueError(
                f"the two sets differ in env, scheduler or budget: {next(iter(a.values())).key} "
                f"against {next(iter(b.values())).key}"
            )
        text = compare(a, b, tuple(args.labels))
    except ValueError as error:
        print(f"compare_runs: error: {error}", file=sys.stderr)
        sys.exit(2)
    write_markdown(
        text,
        "python benchmarks/compare_runs.py "
        + " ".join(f'"{x}"' if " " in x else x for x in (argv if argv is not None else sys.argv[1:])),
        args.out,
    )


if __name__ == "__main__":
    main()
