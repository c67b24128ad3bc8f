"""Tiny-budget runs of the real CLI (`python -m ecode.train`)."""

import json
from pathlib import Path

import pytest
import torch

from ecode.config import compose
from tests.cli import ROOT, TINY, cli, cli_process

SUMMARY_KEYS = {
    "env",
    "scheduler",
    "seed",
    "best_design",
    "best_score",
    "final_return_mean",
    "final_return_std",
    "env_steps",
    "budget_steps",
    "wall_time_s",
    "n_trials",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "scheduler,policy_mode,n_trials,extra",
    [
        ("random_search", "per_design", 4, []),  # 12 units // 3
        ("hyperband", "per_design", 6, []),  # (3,1)(1,3) | (2,3)
        ("ecode", "shared", 6, []),  # a rung's trials trained together
        ("ecode", "shared", 6, ["concurrent_trials=false"]),
        ("hyperband", "shared", 6, []),  # ablation: forward HyperBand with the shared UPN
    ],
)
def test_cli_run_writes_summary_and_journal(tmp_path, scheduler, policy_mode, n_trials, extra):
    out = cli(
        f"scheduler={scheduler}", f"scheduler.policy_mode={policy_mode}", f"hydra.run.dir={tmp_path}", *TINY, *extra
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["scheduler"] == scheduler and summary["policy_mode"] == policy_mode
    assert summary["n_trials"] == n_trials
    assert set(summary["best_design"]) == {"pole_length"}
    assert 0.1 <= summary["best_design"]["pole_length"] <= 3.0
    assert 0.95 * 1600 <= summary["env_steps"] <= 1600 == summary["budget_steps"]
    trials = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert len(trials) == n_trials
    assert sum(t["steps"] for t in trials) == summary["env_steps"]
    assert {"bracket", "rung", "design", "steps", "score", "wall_time_s"} <= trials[0].keys()
    assert max(t["score"] for t in trials) == summary["best_score"]
    assert (tmp_path / "policy.pt").exists()
    assert summary["final_policy"] == "best" and set(torch.load(tmp_path / "best_policy.pt")) == {"actor", "critic"}
    by_policy = summary["final_returns_by_policy"]
    assert set(by_policy) == {"best", "latest"} and by_policy["best"] == summary["final_returns"]
    assert json.loads((tmp_path / "best_design.json").read_text()) == summary["best_design"]
    # per-trial and per-PPO-iteration metrics through TorchRL's CSV logger
    logged = {f"{p.parent.name}/{p.stem}" for p in (tmp_path / "logs").rglob("*.csv")}
    assert {"trial/score", "trial/env_steps", "ppo/loss_objective", "ppo/loss_critic", "ppo/frames"} <= logged
    rows = (tmp_path / "logs" / "ecode" / "scalars" / "ppo" / "frames.csv").read_text().splitlines()
    assert sum(float(row.split(",")[1]) for row in rows) == summary["env_steps"]  # one row per PPO batch


@pytest.mark.slow
@pytest.mark.parametrize("final_policy,kept_is_final", [("latest", True), ("best", False)])
def test_latest_final_policy_is_the_best_designs_policy_after_all_its_trials(tmp_path, final_policy, kept_is_final):
    # per-design policies; on seed 6 the best design's promoted trial scores below its first one. Its policy ends
    # its training with that last trial, so `latest` keeps its final policy and `best` the one of its first trial
    out = cli("scheduler=hyperband", "seed=6", f"final_policy={final_policy}", f"hydra.run.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    trials = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    best = next(t for t in trials if t["trial_id"] == summary["best_trial"])
    assert [t["trial_id"] for t in trials if t["config_id"] == best["config_id"]][-1] > best["trial_id"]
    kept = torch.load(tmp_path / "best_policy.pt")["actor"]
    final = torch.load(tmp_path / "policy.pt", weights_only=False)["policies"][best["config_id"]]["actor"]
    assert summary["final_policy"] == final_policy and kept.keys() == final.keys()
    assert all(torch.equal(kept[name], final[name]) for name in kept) == kept_is_final


@pytest.mark.slow
def test_every_final_policy_records_the_same_best_and_latest_returns(tmp_path):
    # seed 6's best design trains again after its best trial (see above), so `best` and `latest` differ; each
    # run plays both from its final evaluation's start states, whichever policy its final return uses
    recorded = {}
    for final_policy in ("best", "latest", "last"):
        run_dir = tmp_path / final_policy
        out = cli("scheduler=hyperband", "seed=6", f"final_policy={final_policy}", f"hydra.run.dir={run_dir}", *TINY)
        assert out.returncode == 0, out.stderr
        summary = json.loads((run_dir / "summary.json").read_text())
        recorded[final_policy] = summary["final_returns_by_policy"]
        assert set(recorded[final_policy]) == {"best", "latest"}
        if final_policy != "last":
            assert recorded[final_policy][final_policy] == summary["final_returns"]
    assert recorded["best"] == recorded["latest"] == recorded["last"]


@pytest.mark.slow
def test_cli_acrobot(tmp_path):
    # the real `python -m ecode.train`, in a process of its own: the other tests call its entry point in theirs
    out = cli_process("env=acrobot", f"hydra.run.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["best_design"]) == {"link_length_1", "link_length_2", "link_mass_1", "link_mass_2"}


@pytest.mark.slow
def test_multirun_sweeps_seeds_and_schedulers(tmp_path):
    out = cli("-m", "seed=0,1", "scheduler=random_search,ecode", f"hydra.sweep.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    summaries = sorted(p.parent.name.split(",")[0] for p in tmp_path.rglob("summary.json"))
    assert summaries == [
        "cartpole_ecode_seed0",
        "cartpole_ecode_seed1",
        "cartpole_random_search_seed0",
        "cartpole_random_search_seed1",
    ]


@pytest.mark.parametrize(
    "score, minimum, reason",
    [
        ("train", 768, "(one PPO batch of ppo.frames_per_batch=64)"),
        ("eval", 6768, "(one PPO batch of ppo.frames_per_batch=64 and ppo.eval_episodes=1 evaluation episodes"),
    ],
)
def test_budget_too_small_states_the_minimum(tmp_path, score, minimum, reason):
    # 12 units of at least 64 frames, plus a 500-step CartPole evaluation episode under ppo.score=eval
    out = cli(f"hydra.run.dir={tmp_path}", *TINY, "budget.total_steps=500", f"ppo.score={score}", "ppo.eval_episodes=1")
    assert out.returncode == 2
    assert "budget.total_steps=500 is too small" in out.stderr
    assert f"minimum is budget.total_steps={minimum}" in out.stderr
    assert reason in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("env,stagger", [("cartpole", 0.0), ("hopper", 0.5), ("walker2d", 0.0), ("humanoid", 0.0)])
def test_hopper_staggers_its_sub_envs_first_episodes_by_default(env, stagger):
    assert compose([f"env={env}"]).ppo.stagger == stagger


@pytest.mark.parametrize(
    "env,overlap,refresh",
    [
        ("cartpole", False, False),
        ("hopper", True, True),
        ("walker2d", True, True),
        ("humanoid", True, False),
        ("ant", False, False),
    ],
)
def test_hopper_walker2d_and_humanoid_overlap_collection_by_default(env, overlap, refresh):
    ppo = compose([f"env={env}"]).ppo
    assert (ppo.overlap, ppo.overlap_refresh) == (overlap, refresh)


def test_same_seed_same_search(tmp_path):
    runs = []
    for name in ("a", "b"):
        assert cli(f"hydra.run.dir={tmp_path / name}", *TINY).returncode == 0
        runs.append(
            [
                {k: v for k, v in json.loads(line).items() if not k.endswith("time_s")}
                for line in (tmp_path / name / "trials.jsonl").read_text().splitlines()
            ]
        )
    assert runs[0] == runs[1]


MUJOCO = ["hopper", "walker2d", "ant", "ant_broken", "humanoid", "max_humanoid"]


@pytest.mark.slow
# each env once, the schedulers in turn (each twice): building the env does not depend on the scheduler,
# and a CLI run costs about 7 s, most of it imports
@pytest.mark.parametrize("env,scheduler", list(zip(MUJOCO, ["random_search", "hyperband", "ecode"] * 2)))
def test_cli_mujoco(tmp_path, env, scheduler):
    import mujoco

    out = cli(f"env={env}", f"scheduler={scheduler}", f"hydra.run.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["env"] == env and summary["n_failed_trials"] == 0
    assert 0.95 * 1600 <= summary["env_steps"] <= 1600
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "best_design.xml"))
    assert model.nu > 0


@pytest.mark.slow
def test_cli_survives_designs_that_explode(tmp_path):
    out = cli("env=hopper", "+env.kwargs.explode_at_step=3", f"hydra.run.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    trials = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert len(trials) == 6 and all(t["failed"] and t["score"] is None for t in trials)
    assert all("explo" in t["error"] or "NaN" in t["error"] or "non-finite" in t["error"] for t in trials), trials[0]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_failed_trials"] == 6 and summary["final_return_mean"] is None and summary["final_error"]


@pytest.mark.slow
def test_cli_batched_mujoco_backend_gives_the_same_search(tmp_path):
    journals = []
    for backend in ("gymnasium", "batched"):
        out = cli("env=hopper", f"env.backend={backend}", f"hydra.run.dir={tmp_path / backend}", *TINY)
        assert out.returncode == 0, out.stderr
        journals.append(
            [
                {k: v for k, v in json.loads(line).items() if not k.endswith("time_s")}
                for line in (tmp_path / backend / "trials.jsonl").read_text().splitlines()
            ]
        )
    assert journals[0] == journals[1]


@pytest.mark.slow
def test_cli_runs_an_ecode_search_on_the_warp_backend(tmp_path):
    # warp's CPU device launches each kernel from Python, so steps are slow whatever the number of worlds:
    # many sub-envs, short episodes, no second process to start
    small = ["ppo.num_envs=32", "ppo.min_steps_per_env=2", "+env.kwargs.max_episode_steps=10"]
    small += ["ppo.overlap=false", "ppo.overlap_refresh=false"]
    out = cli("env=hopper", "env.backend=warp", f"hydra.run.dir={tmp_path}", *TINY, *small)
    assert out.returncode == 0, out.stderr
    assert "for correctness checks" in out.stderr  # the warning that warp's CPU device is slow
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_failed_trials"] == 0 and summary["final_return_mean"] is not None
    assert 0.95 * 1600 <= summary["env_steps"] <= 1600
    trials = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert len(trials) == 6 and all(t["score"] is not None for t in trials)


def test_cli_env_robot_runs_a_users_robot_yaml(tmp_path):
    import gymnasium.envs.mujoco

    # the user's own MJCF file (here a copy of gymnasium's hopper), next to its robot YAML
    xml = Path(gymnasium.envs.mujoco.__file__).parent / "assets" / "hopper.xml"
    (tmp_path / "stubby.xml").write_text(xml.read_text())
    text = (ROOT / "ecode" / "envs" / "mujoco" / "robots" / "hopper.yaml").read_text()
    robot = tmp_path / "stubby.yaml"
    robot.write_text(
        text.replace("name: hopper", "name: stubby")
        .replace("high: 4.0", "high: 1.5")
        .replace("base_xml: hopper.xml", "base_xml: stubby.xml")
    )
    assert "base_xml: stubby.xml" in robot.read_text()
    run_dir = tmp_path / "run"
    out = cli("env=robot", f"env.robot={robot}", "env.name=stubby", f"hydra.run.dir={run_dir}", *TINY)
    assert out.returncode == 0, out.stderr
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["env"] == "stubby" and set(summary["best_design"]) == {"leg_length", "foot_length"}
    assert all(0.25 <= v <= 1.5 for v in summary["best_design"].values())
    assert (run_dir / "best_design.xml").exists()


@pytest.mark.parametrize(
    "logger,pattern",
    [("tensorboard", "logs/ecode/events.out.tfevents.*"), ("wandb", "wandb/offline-run-*/run-*.wandb")],
)
def test_cli_logs_to_tensorboard_and_offline_wandb(tmp_path, logger, pattern, monkeypatch):
    monkeypatch.delenv("WANDB_MODE", raising=False)
    out = cli(f"hydra.run.dir={tmp_path}", *TINY, f"logger={logger}")
    assert out.returncode == 0, out.stderr
    assert list(tmp_path.glob(pattern)), sorted(str(p) for p in tmp_path.rglob("*"))[:20]
