"""Which of the CPU's instruction-set paths change a run's numbers, and whether pinning them makes runs portable.

Usage:
    python -m benchmarks.portability [--env hopper] [--budget 60000] [--out benchmarks/results/portability]

A run's numbers depend on its seed alone on one machine, but on another CPU the same command can give other
numbers. Each library that picks its code path from the CPU is a suspect: torch's ATen kernels (AVX2 or AVX-512,
``ATEN_CPU_CAPABILITY``), MKL's matrix products (``MKL_ENABLE_INSTRUCTIONS``, ``MKL_CBWR``), numpy's dispatched
loops (``NPY_DISABLE_CPU_FEATURES``) and the code ``torch.compile`` generates for this CPU (``ppo.compile``).
Another CPU cannot be borrowed here, so each path is switched on this one: the same small search runs once per
setting, each in a fresh process, and every trial's score is compared with the plain run's. A setting that
changes the scores shows that the path it switches is one that differs between machines. The portable settings
(:data:`PORTABLE`) are then run under each instruction-set
restriction in turn: if all of those give the same scores, pinned runs do not depend on the CPU's vector
instructions. Wall time per run is reported beside, as the cost of the portable settings.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ecode.rundata import read_trials

ROOT = Path(__file__).resolve().parents[1]
#: the portable settings: torch's kernels and MKL's on the code paths every x86-64 CPU runs, nothing compiled
PORTABLE = {"env": {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}, "overrides": ["ppo.compile=false"]}
EAGER = ["ppo.compile=false"]
#: (label, environment variables, CLI overrides): each run differs from the plain one (eager PPO, as the portable
#: settings need) in one path
SETTINGS = [
    ("plain (ppo.compile=false)", {}, EAGER),
    ("torch.compile on (the env's default)", {}, []),
    ("torch.compile with ATEN_CPU_CAPABILITY=default", {"ATEN_CPU_CAPABILITY": "default"}, []),
    ("torch kernels without AVX2 (ATEN_CPU_CAPABILITY=default)", {"ATEN_CPU_CAPABILITY": "default"}, EAGER),
    ("MKL limited to AVX (MKL_ENABLE_INSTRUCTIONS=AVX)", {"MKL_ENABLE_INSTRUCTIONS": "AVX"}, EAGER),
    ("MKL in its compatible mode (MKL_CBWR=COMPATIBLE)", {"MKL_CBWR": "COMPATIBLE"}, EAGER),
    ("numpy without AVX2 and FMA (NPY_DISABLE_CPU_FEATURES)", {"NPY_DISABLE_CPU_FEATURES": "AVX2 FMA3"}, EAGER),
    ("portable", PORTABLE["env"], PORTABLE["overrides"]),
    ("portable, MKL limited to AVX", {**PORTABLE["env"], "MKL_ENABLE_INSTRUCTIONS": "AVX"}, PORTABLE["overrides"]),
    (
        "portable, numpy without AVX2 and FMA",
        {**PORTABLE["env"], "NPY_DISABLE_CPU_FEATURES": "AVX2 FMA3"},
        PORTABLE["overrides"],
    ),
]


def run_search(env_name: str, budget: int, env_vars: dict, overrides: list[str]) -> dict:
    """One small ECoDe search in a fresh process; its trial scores and wall time."""
    with tempfile.TemporaryDirectory() as run_dir:
        args = [
            f"env={env_name}",
            "scheduler.search.max_resource=3",
            f"budget.total_steps={budget}",
            "final_eval_episodes=2",
            "progress=false",
            "logger=",
            f"hydra.run.dir={run_dir}",
            *overrides,
        ]
        started = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-m", "ecode.train", *args],
            cwd=ROOT,
            env={**os.environ, **env_vars},
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - started
        if out.returncode != 0:  # kept as the row's result: a setting that cannot run is a finding too
            lines = out.stderr.splitlines()
            error = next((line for line in lines if "error:" in line), None) or next(
                (line for line in lines if "error" in line.lower()), "no error line"
            )
            return {"scores": [], "final_return": None, "wall_s": wall, "error": error.strip()[:160]}
        trials = read_trials(run_dir)
        summary = json.loads((Path(run_dir) / "summary.json").read_text())
    return {"scores": [t["score"] for t in trials], "final_return": summary["final_return_mean"], "wall_s": wall}


def first_difference(scores: list[float], reference: list[float]) -> str:
    """``"same"``, or the first trial whose score differs from the reference's."""
    if not scores:
        return "failed"
    for i, (a, b) in enumerate(zip(scores, reference)):
        if a != b:
            return f"trial {i}: {a!r} against {b!r}"
    return "same" if len(scores) == len(reference) else f"{len(scores)} trials against {len(reference)}"


def markdown(env_name: str, budget: int, results: list[dict], command: str) -> str:
    plain = results[0]["scores"]
    portable = next(r for r in results if r["label"] == "portable")["scores"]
    lines = [
        f"# Which CPU paths change a run's numbers ({env_name}, {budget} env steps)",
        "",
        f"Produced by `{command}`. Every row is the same small ECoDe search (seed 0) in a fresh process; "
        "its trial scores are compared with the plain run's and with the portable run's.",
        "",
        "| setting | against the plain run | against the portable run | final return | wall time (s) |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        final = "-" if r["final_return"] is None else f"{r['final_return']:.2f}"
        lines.append(
            f"| {r['label']} | {first_difference(r['scores'], plain)} | {first_difference(r['scores'], portable)} "
            f"| {final} | {r['wall_s']:.1f} |"
        )
    failed = [r for r in results if r.get("error")]
    if failed:
        lines += ["", "Failed runs, with the first line of their error:", ""]
        lines += [f"- {r['label']}: `{r['error']}`" for r in failed]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="hopper")
    parser.add_argument("--budget", type=int, default=60_000)
    parser.add_argument("--out", default="benchmarks/results/portability")
    args = parser.parse_args(argv)
    results = []
    for label, env_vars, overrides in SETTINGS:
        result = {"label": label, "env_vars": env_vars, "overrides": overrides}
        result.update(run_search(args.env, args.budget, env_vars, overrides))
        print(f"{label}: {first_difference(result['scores'], results[0]['scores']) if results else 'reference'}")
        results.append(result)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m benchmarks.portability " + " ".join(argv if argv is not None else sys.argv[1:])
    (out / f"{args.env}.json").write_text(json.dumps(results, indent=1) + "\n")
    (out / f"{args.env}.md").write_text(markdown(args.env, args.budget, results, command.strip()))


if __name__ == "__main__":
    main()
