"""How much of PPO's clipped gradient is the critic's, on one design, per reward scale.

Usage:
    python -m benchmarks.grad_clip_share [--env humanoid] [--steps 200000] [--seed 0]
        [--settings JSON ...] [--out benchmarks/results/grad_clip_share]

PPO clips the norm of the actor's and the critic's gradients together (``ppo.max_grad_norm``), so when the
critic's gradient is large, the clip shrinks the actor's step with it. The critic's gradient grows with its
value targets, which scale with ``ppo.reward_scale``. For each setting (``PPOConfig`` fields over the env's
defaults, as in ``benchmarks/sample_efficiency.py``) this trains the env's default design for ``--steps`` env
steps and records, at every minibatch step, the gradient norms of the actor and of the critic before the clip.
It reports, per quarter of the training: the share of steps that were clipped, the median total norm, the
critic's median share of the squared norm, and the median factor the clip scaled the actor's gradient by.
Writes ``<out>.json`` and ``<out>.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import json
import shlex
import statistics
import sys

import torch

from benchmarks import write_result
from benchmarks.sample_efficiency import label_of
from benchmarks.throughput import ROOT, default_settings
from ecode.envs import get_design_space, make_env
from ecode.upn import PPOTrainer
from ecode.upn.ppo import PPOPolicy

QUARTERS = 4


def _norm(params) -> float:
    grads = [p.grad.detach().reshape(-1) for p in params if p.grad is not None]
    return float(torch.linalg.vector_norm(torch.cat(grads))) if grads else 0.0


@contextlib.contextmanager
def recording_norms(policy: PPOPolicy, records: list[dict]):
    """Within the block, each gradient clip of ``policy``'s update first appends its actor's, its critic's and
    the total gradient norm (before the clip) to ``records``; the clip itself is unchanged."""
    clip = torch.nn.utils.clip_grad_norm_
    actor, critic = list(policy.actor.parameters()), list(policy.critic.parameters())

    def recording_clip(params, max_norm, *args, **kwargs):
        norms = {"actor": _norm(actor), "critic": _norm(critic)}
        total = clip(params, max_norm, *args, **kwargs)
        records.append({**norms, "total": float(total), "max": float(max_norm)})
        return total

    torch.nn.utils.clip_grad_norm_ = recording_clip
    try:
        yield records
    finally:
        torch.nn.utils.clip_grad_norm_ = clip


def measure(env: str, setting: dict, seed: int, steps: int) -> list[dict]:
    """Train ``env``'s default design for ``steps`` under ``setting`` (eager, one process) and return every
    minibatch step's gradient norms."""
    base, kwargs = default_settings(env)
    if "nthread" in kwargs:
        kwargs["nthread"] = 1
    fields = {k: v for k, v in setting.items() if k != "label"}
    # eager and in one process, so that the recorded clip is the one that runs
    cfg = dataclasses.replace(base, **fields, compile=False, overlap=False, overlap_refresh=False)
    trainer = PPOTrainer(functools.partial(make_env, env, **kwargs), cfg, seed=seed)
    design = get_design_space(env).default
    records: list[dict] = []
    try:
        with recording_norms(trainer.policy(design), records):
            torch.manual_seed(seed)
            trainer.train(design, steps)
    finally:
        trainer.close()
    return records


def summarize(records: list[dict]) -> list[dict]:
    """Per quarter of the steps: share clipped, median total norm, critic's median share of the squared norm,
    and the median factor by which the clip scaled the gradient."""
    size = max(1, len(records) // QUARTERS)
    rows = []
    for q in range(QUARTERS):
        part = records[q * size : (q + 1) * size if q < QUARTERS - 1 else None]
        if not part:
            continue
        rows.append(
            {
                "quarter": q + 1,
                "steps": len(part),
                "clipped": sum(r["total"] > r["max"] for r in part) / len(part),
                "total_norm": statistics.median(r["total"] for r in part),
                "critic_share": statistics.median(r["critic"] ** 2 / max(r["total"] ** 2, 1e-30) for r in part),
                "actor_norm": statistics.median(r["actor"] for r in part),
                "scale": statistics.median(min(1.0, r["max"] / max(r["total"], 1e-30)) for r in part),
            }
        )
    return rows


def to_markdown(results: dict[str, list[dict]], env: str, steps: int, seed: int, command: str) -> str:
    lines = [
        f"# PPO's joint gradient clip on {env}: how much of the gradient is the critic's",
        "",
        f"Default design, {steps:,} env steps, seed {seed}, eager PPO in one process. Per quarter of the minibatch "
        "steps: the share of steps whose gradient norm exceeded `max_grad_norm` (and was clipped), the median "
        "norm before the clip, the critic's median share of the squared norm, the actor's median norm before "
        "the clip, and the median factor the clip scaled both by.",
        "",
        f"Command: `{command}`",
        "",
        "| setting | quarter | steps | clipped | total norm | critic's share | actor norm | clip factor |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, rows in results.items():
        for r in rows:
            lines.append(
                f"| {label} | {r['quarter']} | {r['steps']} | {r['clipped']:.0%} | {r['total_norm']:.3g} | "
                f"{r['critic_share']:.1%} | {r['actor_norm']:.3g} | {r['scale']:.3g} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="humanoid")
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--settings",
        nargs="+",
        type=json.loads,
        default=[{}, {"reward_scale": 0.01}],
        help="PPOConfig fields over the env's defaults, one JSON object per setting",
    )
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "grad_clip_share"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    command = shlex.join(["python", "-m", "benchmarks.grad_clip_share", *(sys.argv[1:] if argv is None else argv)])
    results = {}
    for setting in args.settings:
        label = label_of(setting)
        results[label] = summarize(measure(args.env, setting, args.seed, args.steps))
        print(label, results[label][-1], flush=True)
    write_result(args.out, to_markdown(results, args.env, args.steps, args.seed, command), results)


if __name__ == "__main__":
    main()
