"""The paper's tables at today's defaults: run their sweeps, collect the runs, write their docs pages.

Usage:
    python -m benchmarks.paper TABLE [--report-only] [--dry-run] [--envs ENV ...] [--schedulers NAME ...]
                                     [--extra OVERRIDE ...] [--last-start HH:MM]

TABLE is one of ``table2`` (final return of six methods on six envs, with the
paper's claims tested, and Table 4's wall times), ``table3`` (CartPole's pole
length per budget), ``constrained_design`` (Ant with a broken leg) or
``scalability`` (MaxHumanoid). Each sweep runs ``python -m ecode.train -m ...``
into ``runs/paper/<table>`` (not committed: checkpoints and policies); a sweep
that was cut off continues where it stopped when the command runs again, and
finished runs are only re-evaluated. A run already collected into the table's
data is not run again (unless its final return was played under another
``final_policy`` than its env's today), so a fresh checkout (without
``runs/paper``) goes on with the runs that are still missing. After each
sweep the finished runs are collected into ``docs/results/<table>/`` (``runs.jsonl``, ``trials.jsonl.gz``)
and the page ``docs/results/<table>/index.md`` and its figures are written
from that data by ``python -m ecode.report``. ``--report-only`` skips the
sweeps and remakes the page from the runs finished so far; ``--extra`` adds
overrides to every run (``env.nthread=1`` while other work shares the cores;
only overrides that change speed, never numbers, keep the runs comparable);
``--envs`` and ``--schedulers`` run just those envs' or methods' runs, so that
two commands can share a table's runs between them, each on its own cores.
Each run is its own ``ecode.train`` command, so that a run that fails stops
only itself and ``--last-start`` (a time of day, its next occurrence, or a
date and time) can stop the sweeps between runs: no run starts after it, and
the runs started before it run to their end (a machine lent until a set time
ends its sweeps with whole runs).
``table2`` also rewrites the README's headline table from its data.
"""

from __future__ import annotations

import argparse
import functools
import json
import re
import shlex
import subprocess
import sys
from datetime import datetime, time, timedelta
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNS = Path("runs") / "paper"
PAGES = Path("docs") / "results"
MAIN_METHODS = "scheduler=ecode,hyperband,random_search"
BASELINES = "scheduler=transform2act,nlimb,coadaptation"
#: each table's sweeps (Hydra multirun arguments), the report parts its page shows, and the tables whose
#: runs it also reads
TABLES = {
    "table2": {
        "sweeps": [
            f"env=cartpole,acrobot {MAIN_METHODS} seed=range(0,10)",
            f"env=cartpole,acrobot {BASELINES} seed=range(0,5)",
            f"env=hopper,walker2d,ant,humanoid {MAIN_METHODS} seed=range(0,5)",
            f"env=hopper,walker2d,ant,humanoid {BASELINES} seed=range(0,3)",
        ],
        "tables": ["table2", "table4", "designs"],
        "reads": [],
        "title": "Table 2: final return of six methods on six envs (with Table 4's wall times)",
    },
    "table3": {
        "sweeps": [
            f"env=cartpole {MAIN_METHODS} seed=range(0,10) budget.total_steps=710000 ppo.frames_per_batch=1024",
            f"env=cartpole {MAIN_METHODS} seed=range(0,10) budget.total_steps=2840000",
        ],
        "tables": ["table3"],
        "reads": ["table2"],  # its 2.13M column is Table 2's CartPole runs
        "title": "Table 3: CartPole's pole length per budget",
    },
    "constrained_design": {
        "sweeps": [f"env=ant_broken {MAIN_METHODS} seed=range(0,3)"],
        "tables": ["table2", "table4", "designs"],
        "reads": [],
        "title": "Constrained design: Ant with a broken leg",
        "note": (
            "The paper's claim (Constrained Design): with the front-left leg's ground-contact link removed, "
            '"the resultant design had the other front leg (i.e., right leg) shortened and the hind legs '
            "elongated, resembling a Kangaroo rat.\" The legs are named as in Ant-v5's XML: leg 1 is "
            "`front_left_leg` (its lower link removed), leg 2 `front_right_leg`, leg 3 `back_leg` and leg 4 "
            "`right_back_leg`. The claim holds where the found designs below have leg 2's links under 1× their "
            "default and legs 3 and 4 over it."
        ),
    },
    "scalability": {
        "sweeps": [
            "env=max_humanoid scheduler=ecode seed=range(0,3)",
            "env=max_humanoid scheduler=hyperband,random_search seed=range(0,3)",
        ],
        "tables": ["table2", "table4", "designs"],
        "reads": [],
        "title": "Scalability: MaxHumanoid's 16 design parameters",
        "note": (
            "The paper's claim (Scalability): with 16 design parameters and 10.2M steps, ECoDe is "
            '"able to identify the best co-design and learn the complex task of humanoid walking." A humanoid '
            "that stays up for its whole 1000-step episode collects about 5000 of healthy reward standing still, "
            "so a final return says whether it stays up and the GIF of the best design's episode "
            "(`python -m ecode.render`) whether it walks."
        ),
    },
}


def sweep_command(table: str, sweep: str, extra: list[str]) -> list[str]:
    """The ``python -m ecode.train -m`` command of one of ``table``'s sweeps."""
    return [
        sys.executable,
        "-m",
        "ecode.train",
        "-m",
        *shlex.split(sweep),
        *extra,
        "progress=false",
        f"hydra.sweep.dir={RUNS / table}",
    ]


def sweep_seeds(value: str) -> list[int]:
    """The seeds of a sweep's ``seed=`` value: ``range(a,b)`` or a comma-separated list.

    Examples:
        >>> sweep_seeds("range(0,3)"), sweep_seeds("4,7")
        ([0, 1, 2], [4, 7])
    """
    found = re.fullmatch(r"range\((\d+),(\d+)\)", value.replace(" ", ""))
    if found:
        return list(range(int(found[1]), int(found[2])))
    return [int(seed) for seed in value.split(",")]


@functools.cache
def env_final_policy(env: str) -> str:
    """The ``final_policy`` that ``env``'s config gives a run (``conf/env/<env>.yaml``)."""
    from ecode.config import compose

    return compose([f"env={env}"]).final_policy


def is_current(run: dict) -> bool:
    """Whether a collected run's final return was played under the policy its env plays today (or under one its
    settings chose), so that rerunning its command would not change it."""
    settings = run.get("settings") or ""
    chosen = any(part.startswith("final_policy=") for part in settings.split(","))
    return chosen or run.get("final_policy", "best") == env_final_policy(run["env"])


def collected_runs(table: str) -> set[tuple[str, str, int, str]]:
    """``(env, scheduler, seed, settings)`` of every run collected into ``docs/results/<table>/`` that is
    current (:func:`is_current`); the others run again."""
    data = ROOT / PAGES / table / "runs.jsonl"
    if not data.exists():
        return set()
    runs = (json.loads(line) for line in data.read_text().splitlines() if line.strip())
    return {(run["env"], run["scheduler"], run["seed"], run.get("settings") or "") for run in runs if is_current(run)}


def pending_sweeps(
    sweep: str,
    collected: set[tuple[str, str, int, str]],
    envs: list[str] | None = None,
    schedulers: list[str] | None = None,
) -> list[str]:
    """``sweep`` split into one sweep per env and scheduler, over just the seeds not in ``collected`` (and just
    the envs in ``envs`` and the schedulers in ``schedulers``, if given).

    Examples:
        >>> pending_sweeps("env=a,b scheduler=x seed=range(0,3)", {("a", "x", 0, ""), ("a", "x", 2, "")})
        ['env=a scheduler=x seed=1', 'env=b scheduler=x seed=0,1,2']
        >>> pending_sweeps("env=a,b scheduler=x seed=range(0,1)", set(), envs=["b"])
        ['env=b scheduler=x seed=0']
        >>> pending_sweeps("env=a scheduler=x,y seed=range(0,1)", set(), schedulers=["y"])
        ['env=a scheduler=y seed=0']
        >>> pending_sweeps("env=a scheduler=x seed=range(0,1) ppo.lr=0.1", {("a", "x", 0, "ppo.lr=0.1")})
        []
    """
    from ecode.api import settings_dirname

    picked = ("env", "scheduler", "seed")
    args = shlex.split(sweep)
    parts = dict(arg.split("=", 1) for arg in args if arg.split("=", 1)[0] in picked)
    rest = [arg for arg in args if arg.split("=", 1)[0] not in picked]
    settings = settings_dirname(rest)
    pending = []
    for env in [env for env in parts["env"].split(",") if envs is None or env in envs]:
        for scheduler in [s for s in parts["scheduler"].split(",") if schedulers is None or s in schedulers]:
            seeds = [s for s in sweep_seeds(parts["seed"]) if (env, scheduler, s, settings) not in collected]
            if seeds:
                args = [f"env={env}", f"scheduler={scheduler}", "seed=" + ",".join(map(str, seeds)), *rest]
                pending.append(shlex.join(args))
    return pending


def single_runs(sweep: str) -> list[str]:
    """A pending sweep (:func:`pending_sweeps`) as one sweep per seed.

    Examples:
        >>> single_runs("env=a scheduler=x seed=1,3 ppo.lr=0.1")
        ['env=a scheduler=x seed=1 ppo.lr=0.1', 'env=a scheduler=x seed=3 ppo.lr=0.1']
    """
    args = shlex.split(sweep)
    at = next(i for i, arg in enumerate(args) if arg.startswith("seed="))
    return [shlex.join([*args[:at], f"seed={seed}", *args[at + 1 :]]) for seed in sweep_seeds(args[at][5:])]


def last_start_time(value: str, now: datetime | None = None) -> datetime:
    """``--last-start``'s time: ``HH:MM`` (the next time this machine's clock reads it: today, or tomorrow once
    today's has passed, so that a session running past midnight can name a time after it) or an ISO date and
    time; one with a UTC offset becomes this machine's local time, as :func:`run_sweeps` compares it with
    ``datetime.now()``.

    Examples:
        >>> last_start_time("2026-12-24T21:30")
        datetime.datetime(2026, 12, 24, 21, 30)
        >>> last_start_time("00:30", now=datetime(2026, 12, 24, 23, 40))
        datetime.datetime(2026, 12, 25, 0, 30)
    """
    now = datetime.now() if now is None else now
    try:
        if re.fullmatch(r"\d{1,2}:\d{2}", value):
            moment = datetime.combine(now.date(), time.fromisoformat(value.zfill(5)))
            return moment if moment >= now else moment + timedelta(days=1)
        moment = datetime.fromisoformat(value)
        return moment if moment.tzinfo is None else moment.astimezone().replace(tzinfo=None)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{value!r} is neither HH:MM nor an ISO date and time such as 2026-12-24T21:30"
        ) from None


def report_command(table: str) -> list[str]:
    """The ``python -m ecode.report`` command that collects ``table``'s runs and writes its page."""
    spec, page = TABLES[table], PAGES / table
    reads = [str(PAGES / other) for other in spec["reads"] if (ROOT / PAGES / other).exists()]
    runs = [str(RUNS / table)] if (ROOT / RUNS / table).exists() else []
    return [
        sys.executable,
        "-m",
        "ecode.report",
        *runs,
        "--collect",
        str(page),
        *(["--also", *reads] if reads else []),
        "--title",
        spec["title"],
        "--command",
        f"python -m benchmarks.paper {table}",
        *(["--note", spec["note"]] if "note" in spec else []),
        "--tables",
        *spec["tables"],
        "--out",
        str(page / "index.md"),
        "--plots",
        str(page / "figures"),
    ]


def run_step(command: list[str], dry_run: bool, check: bool = True) -> None:
    """Prints ``command`` as a user would type it, then runs it from the repository root (unless ``dry_run``)."""
    print(shlex.join(["python", *command[1:]]), flush=True)
    if not dry_run:
        subprocess.run(command, cwd=ROOT, check=check)


README = ROOT / "README.md"
HEADLINE = ("<!-- headline table: python -m benchmarks.paper table2 writes it -->", "<!-- end of headline table -->")


def write_headline() -> None:
    """Rewrites the README's headline table (between the :data:`HEADLINE` markers) from Table 2's data."""
    from ecode.report import find_runs, headline_table

    start, end = HEADLINE
    text = README.read_text()
    if start not in text or end not in text:
        raise SystemExit(f"README.md lacks the headline markers {start!r} ... {end!r}")
    head, rest = text.split(start, 1)
    table = "\n".join(headline_table(find_runs([ROOT / PAGES / "table2"])))
    README.write_text(f"{head}{start}\n{table}\n{end}{rest.split(end, 1)[1]}")


def run_sweeps(args: argparse.Namespace) -> None:
    """Runs the pending runs of ``args.table``'s sweeps one command each, remaking the page after each sweep that
    ran any; stops before the first run that would start after ``args.last_start``."""
    for sweep in TABLES[args.table]["sweeps"]:
        pending = pending_sweeps(sweep, collected_runs(args.table), args.envs, args.schedulers)
        runs = [run for part in pending for run in single_runs(part)]
        for done, run in enumerate(runs):
            if args.last_start is not None and datetime.now() > args.last_start:
                print(f"past --last-start {args.last_start}: {run} and the runs after it not started", flush=True)
                if done:
                    run_step(report_command(args.table), args.dry_run)
                return
            # a run that stops on its error still leaves the other runs to run and collect
            run_step(sweep_command(args.table, run, args.extra), args.dry_run, check=False)
        if runs:
            run_step(report_command(args.table), args.dry_run)  # the page from the runs finished so far


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.paper", description=__doc__.split("\n\n")[0])
    parser.add_argument("table", choices=sorted(TABLES))
    parser.add_argument("--report-only", action="store_true", help="remake the page from the runs finished so far")
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    parser.add_argument("--envs", nargs="*", default=None, help="run just these envs' runs")
    parser.add_argument("--schedulers", nargs="*", default=None, help="run just these schedulers' runs")
    parser.add_argument("--extra", nargs="*", default=[], help="overrides added to every run (speed only)")
    parser.add_argument(
        "--last-start",
        type=last_start_time,
        default=None,
        help="start no run after this time (HH:MM, next occurrence, or 2026-12-24T21:30); started runs finish",
    )
    args = parser.parse_args(argv)
    if args.report_only:
        run_step(report_command(args.table), args.dry_run)
    else:
        run_sweeps(args)
    if args.table == "table2" and not args.dry_run:
        write_headline()


if __name__ == "__main__":
    main()
