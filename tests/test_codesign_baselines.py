"""nLimb, Coadaptation and Transform2Act-style through the run loop: budget, results files, resume."""

import json
from pathlib import Path

import pytest
import torch

from ecode.config import compose
from ecode.runner import run
from ecode.upn import PPOTrainer

BASELINES = ("nlimb", "coadaptation", "transform2act")
# CartPole, 64-frame PPO batches: rounds of 2 designs (nLimb, Transform2Act) or 5 trials (Coadaptation)
SMALL = {
    "nlimb": ["scheduler.search.designs_per_round=2", "scheduler.search.rounds=4", "scheduler.search.components=2"],
    "transform2act": ["scheduler.search.designs_per_round=2", "scheduler.search.rounds=4"],
    "coadaptation": [
        "scheduler.search.resource=1",
        "scheduler.search.n_trials=5",
        "scheduler.search.initial_random=2",
        "scheduler.search.particles=4",
        "scheduler.search.iterations=2",
    ],
}
PPO = [
    "ppo.num_envs=2",
    "ppo.frames_per_batch=64",
    "ppo.min_steps_per_env=32",
    "ppo.minibatch_size=32",
    "ppo.epochs=1",
    "budget.total_steps=1200",
    "ppo.score=train",  # a 500-step evaluation episode (CartPole's default score) would not fit
    "final_eval_episodes=2",
    "progress=false",
    "logger=",
]
VOLATILE = {"wall_time_s", "update_time_s", "search_wall_time_s"}


@pytest.fixture(autouse=True)
def _keep_torch_threads():
    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


def config(name: str, *extra: str):
    return compose([f"scheduler={name}", *SMALL[name], *PPO, *extra])


def outcome(run_dir: Path):
    trials = [json.loads(line) for line in (run_dir / "trials.jsonl").read_text().splitlines()]
    summary = json.loads((run_dir / "summary.json").read_text())
    strip = lambda d: {k: v for k, v in d.items() if k not in VOLATILE}  # noqa: E731
    return [strip(t) for t in trials], strip(summary)


@pytest.mark.parametrize("name", BASELINES)
def test_a_run_spends_the_budget_and_writes_the_usual_results(name, tmp_path):
    run(config(name), tmp_path)
    trials, summary = outcome(tmp_path)
    n = 4 * 2 + 1 if name != "coadaptation" else 5
    assert len(trials) == summary["n_trials"] == n
    assert summary["scheduler"] == name and summary["policy_mode"] == "shared"
    assert summary["env_steps"] == sum(t["steps"] for t in trials) <= summary["budget_steps"] == 1200
    units = sum(t["resource"] for t in trials)
    assert all(t["steps"] <= t["resource"] * summary["steps_per_unit"] for t in trials)
    assert summary["steps_per_unit"] == 1200 // units
    assert summary["final_return_mean"] is not None and (tmp_path / "best_policy.pt").exists()
    if name != "coadaptation":  # the result is the distribution's mode, trained and scored last
        assert summary["best_trial"] == trials[-1]["trial_id"] and trials[-1]["bracket"] == 4


@pytest.mark.parametrize("name", BASELINES)
def test_a_stopped_run_resumes_to_the_same_end(name, tmp_path, monkeypatch):
    run(config(name), tmp_path / "reference")
    reference = outcome(tmp_path / "reference")
    train_many, calls = PPOTrainer.train_many, []

    def stop_at_the_third_call(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return train_many(self, *args, **kwargs)

    monkeypatch.setattr(PPOTrainer, "train_many", stop_at_the_third_call)
    with pytest.raises(KeyboardInterrupt):
        run(config(name), tmp_path / "stopped")
    monkeypatch.setattr(PPOTrainer, "train_many", train_many)
    run(config(name), tmp_path / "stopped")
    assert outcome(tmp_path / "stopped") == reference


def test_coadaptation_values_designs_with_the_shared_critic(tmp_path):
    summary = run(config("coadaptation"), tmp_path)
    trials = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert summary["n_trials"] == 5
    # trials 2 and 4 are the swarm's maximisers of V(s, θ): inside the box, not one of the random draws
    for k in (2, 4):
        assert 0.1 <= trials[k]["design"]["pole_length"] <= 3.0
    with pytest.raises(ValueError, match="policy_mode=shared"):
        run(config("coadaptation", "scheduler.policy_mode=per_design"), tmp_path / "per_design")


def test_design_values_depend_on_the_design_and_repeat(tmp_path):
    import functools

    from ecode.envs import make_env
    from ecode.upn import PPOConfig

    trainer = PPOTrainer(
        functools.partial(make_env, "cartpole"), PPOConfig(num_envs=4, frames_per_batch=256, min_steps_per_env=64)
    )
    trainer.train((1.0,), steps=512)
    values = trainer.design_values([(0.2,), (1.0,), (2.5,)], start_design=(1.0,))
    assert len(values) == 3 and len(set(values)) == 3
    assert trainer.design_values([(0.2,), (1.0,), (2.5,)], start_design=(1.0,)) == values
    per_design = PPOTrainer(
        functools.partial(make_env, "cartpole"), PPOConfig(num_envs=4, frames_per_batch=256), policy_mode="per_design"
    )
    with pytest.raises(ValueError, match="shared UPN"):
        per_design.design_values([(1.0,)], start_design=(1.0,))
