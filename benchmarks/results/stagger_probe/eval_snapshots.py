"""Evaluate the actor snapshots one trial's rung saved (patch.diff): mode and sampled actions, on the run's best design.

Usage (from the repository root): python benchmarks/results/stagger_probe/eval_snapshots.py RUN_DIR SNAPS_FILE [--episodes 20] [--every 1]
Imports play() from benchmarks/eval_modes.py (run from the repository root).
"""
import argparse
import json
import statistics
import sys
from pathlib import Path

import torch

sys.path.insert(0, "benchmarks")
from eval_modes import MODES, play  # noqa: E402

from ecode.render import load_best_policy  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run")
    parser.add_argument("snaps")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--every", type=int, default=1)
    parser.add_argument("--seed", type=int, default=12345)
    args = parser.parse_args()
    torch.set_num_threads(1)
    saved = torch.load(args.snaps, weights_only=False)
    summary, _, env, actor = load_best_policy(args.run, num_envs=args.episodes, seed=args.seed)
    rows = []
    snaps = saved["snaps"]
    for i in list(range(0, len(snaps), args.every)) + ([len(snaps) - 1] if (len(snaps) - 1) % args.every else []):
        actor.load_state_dict(snaps[i])
        row = {"update": i}
        for name, mode in MODES.items():
            returns, lengths, _ = play(env, actor, args.episodes, mode, args.seed)
            row[name] = round(statistics.fmean(returns), 1)
            row[name + "_len"] = round(statistics.fmean(lengths))
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = {"run": args.run, "trials": saved["trials"], "best_trial": summary["best_trial"],
           "best_score": summary["best_score"], "final_return_mean": summary["final_return_mean"], "rows": rows}
    Path(args.snaps).with_suffix(".json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
