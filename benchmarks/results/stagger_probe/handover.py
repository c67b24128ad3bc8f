"""Play the run's best design from reset with snapshot A for the first K steps, then snapshot B (mode and sampled).

Usage (from the repository root): python benchmarks/results/stagger_probe/handover.py RUN_DIR SNAPS_FILE A B K [K ...]
"""
import copy
import statistics
import sys

import torch

sys.path.insert(0, "benchmarks")
from eval_modes import MODES, play  # noqa: E402

from ecode.render import load_best_policy  # noqa: E402


class Handover:
    """Acts with ``first`` for its first ``k`` calls, then with ``second`` (a fresh one per episode batch)."""

    def __init__(self, first, second, k: int):
        self.first, self.second, self.k, self.calls = first, second, k, 0

    def __call__(self, td):
        self.calls += 1
        return (self.first if self.calls <= self.k else self.second)(td)


def main():
    run, snaps, a, b, *ks = sys.argv[1:]
    torch.set_num_threads(1)
    snaps = torch.load(snaps, weights_only=False)["snaps"]
    _, _, env, actor = load_best_policy(run, num_envs=20, seed=12345)
    first, second = actor, copy.deepcopy(actor)
    first.load_state_dict(snaps[int(a)])
    second.load_state_dict(snaps[int(b)])
    for k in ks:
        for name, mode in MODES.items():
            returns, lengths, _ = play(env, Handover(first, second, int(k)), 20, mode, 12345)
            print(f"A=update {a} for {k} steps, then B=update {b}: {name} return {statistics.fmean(returns):.1f} "
                  f"length {statistics.fmean(lengths):.0f}", flush=True)


if __name__ == "__main__":
    main()
