"""Resident memory of a search, group by group, with and without handing the heap's free pages back to the OS.

Usage:
    python -m benchmarks.heap_growth [--env ant] [--scheduler nlimb] [--steps 400000] [--rounds 20]
                                     [--out benchmarks/results/heap_growth/ant_nlimb]

The run loop calls ``ecode.heap.release_free_memory`` after each trial group: it collects the garbage in
reference cycles, freezes the survivors and trims the C heap (glibc's ``malloc_trim``). This runs the same short
search twice, each in a fresh process: once as the run loop does (``released``) and once with the call replaced
by a no-op (``kept``), and records the process's resident memory after every group and how long each call took.
``--rounds`` sets the design-distribution baselines' rounds (``scheduler.search.rounds``; other schedulers
ignore it), so that a short search still has many groups. Each search writes to a temporary directory.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time

from benchmarks import write_result

MODES = ("kept", "released")
#: the schedulers that ``--rounds`` applies to
ROUNDS_SCHEDULERS = ("nlimb", "transform2act")


def resident_mb() -> float:
    """This process's resident memory (Linux ``/proc/self/statm``)."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * 4096 / 2**20


def child(mode: str, overrides: list[str]) -> None:
    """One search in this process; prints the resident memory after each group as one JSON line."""
    import ecode
    import ecode.runner

    release = ecode.runner.release_free_memory
    series: list[float] = []
    seconds: list[float] = []

    def after_group() -> bool:
        start = time.perf_counter()
        released = release() if mode == "released" else False
        seconds.append(time.perf_counter() - start)
        series.append(round(resident_mb(), 1))
        return released

    ecode.runner.release_free_memory = after_group
    with tempfile.TemporaryDirectory() as run_dir:
        ecode.run(env=overrides[0], scheduler=overrides[1], seed=0, overrides=overrides[2:], run_dir=run_dir)
    print("SERIES" + json.dumps({"series_mb": series, "release_s": seconds}), flush=True)


def measure(mode: str, args: argparse.Namespace) -> dict:
    overrides = [args.env, args.scheduler, f"budget.total_steps={args.steps}", "logger=", "env.nthread=1"]
    if args.scheduler in ROUNDS_SCHEDULERS:
        overrides.append(f"scheduler.search.rounds={args.rounds}")
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.heap_growth", "--child", mode, *overrides],
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"heap_growth: the {mode} search failed:\n{done.stderr[-2000:]}")
    measured = json.loads(done.stdout.rsplit("SERIES", 1)[1])
    series = measured["series_mb"]
    half = len(series) // 2
    return {
        "mode": mode,
        "groups": len(series),
        "first_mb": series[0],
        "last_mb": series[-1],
        "peak_mb": max(series),
        "second_half_mean_mb": statistics.fmean(series[half:]),
        "growth_per_group_mb": (series[-1] - series[0]) / max(1, len(series) - 1),
        "release_ms_mean": 1000 * statistics.fmean(measured["release_s"]),
        "release_ms_max": 1000 * max(measured["release_s"]),
        "series_mb": series,
    }


def to_markdown(rows: list[dict], command: str) -> str:
    lines = [
        "# Resident memory of a search, group by group",
        "",
        "Resident memory after each trial group, in MB, of the same search in two fresh processes: `released` "
        "collects the garbage in reference cycles and trims the heap after each group (what the run loop does), "
        "`kept` does neither; and the time each group's call took, under whatever shared the machine. Command:",
        "",
        f"`{command}`",
        "",
        "| mode | groups | after group 1 | after the last | peak | mean, second half | growth per group | call, ms |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['mode']} | {r['groups']} | {r['first_mb']:.0f} | {r['last_mb']:.0f} | {r['peak_mb']:.0f} | "
            f"{r['second_half_mean_mb']:.0f} | {r['growth_per_group_mb']:+.1f} | "
            f"{r['release_ms_mean']:.1f} (max {r['release_ms_max']:.1f}) |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--child"]:
        child(argv[1], argv[2:])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="ant")
    parser.add_argument("--scheduler", default="nlimb")
    parser.add_argument("--steps", type=int, default=400_000)
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--out", default=None, help="path stem of the .json and .md results")
    args = parser.parse_args(argv)
    rows = []
    for mode in MODES:
        rows.append(measure(mode, args))
        print(json.dumps({k: v for k, v in rows[-1].items() if k != "series_mb"}), flush=True)
    command = "python -m benchmarks.heap_growth " + " ".join(argv)
    page = to_markdown(rows, command)
    print(page)
    write_result(args.out, page, {"command": command, "rows": rows})


if __name__ == "__main__":
    main()
