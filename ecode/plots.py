"""PNG figures of finished runs (matplotlib, headless); used by ``python -m ecode.report --plots DIR``.

* ``best_so_far_<env>.png``: best trial score so far against env steps, one line per
  scheduler (mean ± standard error over seeds);
* ``brackets_<env>_<scheduler>_seed<seed>.png``: one run's brackets, each trial's
  score at its resource, promoted configurations joined and highlighted;
* ``design_vs_score_<env>.png``: each design parameter against the trial score;
* ``search_<env>_<scheduler>_seed<seed>.png``: the score of each trial against the
  env steps spent so far (for ECoDe, the shared UPN's training curve), the best
  configuration's trials marked;
* ``training_<env>_<scheduler>_seed<seed>.png``: the training curve of the final policy, the
  policy the final evaluation ran: its episode return per PPO iteration against the env steps it
  trained on (a shared UPN's are every design's it trained on up to then; a per-design
  policy's, its own design's over the trials it was promoted through). Needs the run's
  ``logger=csv`` files (the default) and trials that record their ``ppo_iterations``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ecode.report import LABELS, Run
from ecode.rundata import best_trial_record

__all__ = ["plot_all"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _best_so_far(run: Run, grid: np.ndarray) -> np.ndarray:
    steps = np.cumsum([t["steps"] for t in run.trials])
    scores = np.array([-np.inf if t["score"] is None else t["score"] for t in run.trials])
    best = np.maximum.accumulate(scores)
    index = np.searchsorted(steps, grid, side="right") - 1
    return np.where(index >= 0, best[np.clip(index, 0, None)], np.nan)


def plot_best_so_far(runs: list[Run], env: str, out: Path) -> Path:
    plt = _pyplot()
    env_runs = [r for r in runs if r.key[0] == env and r.trials]
    top = max(sum(t["steps"] for t in r.trials) for r in env_runs)
    grid = np.linspace(0, top, 200)
    fig, ax = plt.subplots(figsize=(6, 4))
    for scheduler in dict.fromkeys(r.key[1] for r in env_runs):
        curves = np.array([_best_so_far(r, grid) for r in env_runs if r.key[1] == scheduler])
        curves[~np.isfinite(curves)] = np.nan
        with warnings.catch_warnings():  # grid points before a seed's first scored trial are NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(curves, axis=0)
            se = np.nanstd(curves, axis=0, ddof=1) / np.sqrt(len(curves)) if len(curves) > 1 else np.zeros_like(mean)
        ax.plot(grid, mean, label=f"{LABELS.get(scheduler, scheduler)} (n={len(curves)})")
        ax.fill_between(grid, mean - se, mean + se, alpha=0.25)
    ax.set(xlabel="env steps", ylabel="best trial score so far", title=f"{env}: best-so-far score")
    ax.legend()
    return _save(plt, fig, out / f"best_so_far_{env}.png")


def plot_brackets(run: Run, out: Path) -> Path:
    plt = _pyplot()
    brackets = sorted({t["bracket"] for t in run.trials})
    fig, axes = plt.subplots(1, len(brackets), figsize=(3.2 * len(brackets), 3.5), squeeze=False, sharey=True)
    for ax, bracket in zip(axes[0], brackets):
        trials = [t for t in run.trials if t["bracket"] == bracket]
        last_rung = max(t["rung"] for t in trials)
        by_config: dict[int, list[dict]] = {}
        for t in trials:
            by_config.setdefault(t["config_id"], []).append(t)
        for config_trials in by_config.values():
            config_trials.sort(key=lambda t: t["rung"])
            xs = [t["resource"] for t in config_trials]
            ys = [np.nan if t["score"] is None else t["score"] for t in config_trials]
            promoted = len(config_trials) > 1 or config_trials[0]["rung"] == last_rung > 0
            ax.plot(
                xs,
                ys,
                "-o",
                color="C1" if promoted else "0.7",
                markersize=4,
                lw=1.5 if promoted else 0.5,
                zorder=3 if promoted else 1,
            )
        resources = sorted({t["resource"] for t in trials})
        ax.set(xscale="log", xlabel="resource (units)", title=f"bracket {bracket}")
        ax.set_xticks(resources, [str(r) for r in resources])
        ax.minorticks_off()
        ax.set_xlim(resources[0] / 1.5, resources[-1] * 1.5)
    axes[0][0].set_ylabel("trial score")
    s = run.summary
    fig.suptitle(
        f"{s['env']} {LABELS.get(s['scheduler'], s['scheduler'])} seed {s['seed']}: promoted designs in orange"
    )
    return _save(plt, fig, out / f"brackets_{s['env']}_{s['scheduler']}_seed{s['seed']}.png")


def plot_design_vs_score(runs: list[Run], env: str, out: Path) -> Path:
    plt = _pyplot()
    env_runs = [r for r in runs if r.key[0] == env and r.trials]
    names = list(env_runs[0].trials[0]["design"])
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.8 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        for scheduler in dict.fromkeys(r.key[1] for r in env_runs):
            trials = [t for r in env_runs if r.key[1] == scheduler for t in r.trials if t["score"] is not None]
            ax.scatter(
                [t["design"][name] for t in trials],
                [t["score"] for t in trials],
                s=6,
                alpha=0.5,
                label=LABELS.get(scheduler, scheduler),
            )
        ax.set(xlabel=name, ylabel="trial score")
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{env}: design parameters against trial score")
    return _save(plt, fig, out / f"design_vs_score_{env}.png")


def plot_search(run: Run, out: Path) -> Path:
    plt = _pyplot()
    steps = np.cumsum([t["steps"] for t in run.trials])
    scores = np.array([np.nan if t["score"] is None else t["score"] for t in run.trials])
    best_config = (best_trial_record(run.summary, run.trials) or {}).get("config_id")
    best = np.array([t["config_id"] == best_config for t in run.trials])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(steps, scores, ".", color="0.5", label="trial score")
    ax.plot(steps[best], scores[best], "o", color="C3", label="best design's trials")
    s = run.summary
    if s.get("final_return_mean") is not None:
        ax.axhline(s["final_return_mean"], color="C2", ls="--", label="final return")
    ax.set(
        xlabel="env steps",
        ylabel="score",
        title=f"{s['env']} {LABELS.get(s['scheduler'], s['scheduler'])} seed {s['seed']}: trials over the search",
    )
    ax.legend(fontsize=8)
    return _save(plt, fig, out / f"search_{s['env']}_{s['scheduler']}_seed{s['seed']}.png")


def final_policy_spans(run: Run) -> list[tuple[int, int]]:
    """The PPO iteration spans ``[first, end)`` (``trials.jsonl``'s ``ppo_iterations``) that trained the
    final evaluation's policy, in order: the shared UPN's every trial (up to the best one's end with
    ``final_policy=best``, up to the best design's last trial's end with ``latest``), or a per-design
    policy's trials of the best design's configuration. Empty for runs whose trials do not record their spans."""
    s = run.summary
    best = best_trial_record(s, run.trials)
    if best is None or "ppo_iterations" not in best:
        return []
    final_policy = s.get("final_policy", "best")
    if final_policy == "latest":
        best = max((t for t in run.trials if t["config_id"] == best["config_id"]), key=lambda t: t["trial_id"])
    end = None if final_policy == "last" else best["ppo_iterations"][1]
    chosen = [
        t
        for t in run.trials
        if "ppo_iterations" in t
        and (s["policy_mode"] == "shared" or t["config_id"] == best["config_id"])
        and (end is None or t["ppo_iterations"][1] <= end)
    ]
    return sorted({(t["ppo_iterations"][0], t["ppo_iterations"][1]) for t in chosen})


def _scalars(path: Path) -> dict[int, float]:
    """A TorchRL ``CSVLogger`` scalar file (``step,value`` lines) as step -> value."""
    if not path.exists():
        return {}
    rows = (line.split(",") for line in path.read_text().splitlines() if line.strip())
    return {int(float(step)): float(value) for step, value in rows}


def plot_training(run: Run, out: Path) -> Path | None:
    """The final policy's training curve (see the module docstring); None if the run has no CSV logs
    or no recorded spans."""
    scalars = run.path / "logs" / "ecode" / "scalars" / "ppo"  # ecode.runner.make_logger's CSV layout
    returns, frames = _scalars(scalars / "episode_return.csv"), _scalars(scalars / "frames.csv")
    spans = final_policy_spans(run)
    if not returns or not spans:
        return None
    iterations = [i for first, end in spans for i in range(first, end)]
    steps = np.cumsum([frames.get(i, 0.0) for i in iterations])
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    shown = [(x, returns[i]) for x, i in zip(steps, iterations) if i in returns]
    ax.plot([x for x, _ in shown], [y for _, y in shown], color="C0", lw=1, label="episode return per PPO iteration")
    for last in np.cumsum([end - first for first, end in spans])[:-1] - 1:  # each span's last iteration
        if last >= 0:
            ax.axvline(steps[last], color="0.85", lw=0.5, zorder=0)  # where the next trial starts
    s = run.summary
    if s.get("final_return_mean") is not None:
        ax.axhline(s["final_return_mean"], color="C2", ls="--", label="final return")
    whose = "the shared UPN, on all its designs" if s["policy_mode"] == "shared" else "the best design's own policy"
    ax.set(
        xlabel="env steps the policy trained on",
        ylabel="episode return",
        title=f"{s['env']} {LABELS.get(s['scheduler'], s['scheduler'])} seed {s['seed']}: final policy's training\n"
        f"({whose}; grey lines: a new trial)",
    )
    ax.legend(fontsize=8)
    return _save(plt, fig, out / f"training_{s['env']}_{s['scheduler']}_seed{s['seed']}.png")


def plot_all(runs: list[Run], out_dir: str | Path) -> list[Path]:
    """Writes every figure for ``runs`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for env in dict.fromkeys(r.key[0] for r in runs if r.trials):
        env_runs = [r for r in runs if r.key[0] == env and r.trials]
        paths.append(plot_best_so_far(runs, env, out))
        paths.append(plot_design_vs_score(runs, env, out))
        # one bracket diagram and one search curve per scheduler: its lowest seed
        for scheduler in dict.fromkeys(r.key[1] for r in env_runs):
            first = min((r for r in env_runs if r.key[1] == scheduler), key=lambda r: r.summary["seed"])
            paths.append(plot_brackets(first, out))
            paths.append(plot_search(first, out))
            training = plot_training(first, out)
            if training is not None:
                paths.append(training)
    return paths
