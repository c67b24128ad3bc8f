"""Checkpoints: a run killed at any moment and resumed ends exactly as an uninterrupted one."""

import contextlib
import errno
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

import ecode.checkpoint
import ecode.runner
from ecode.api import settings_dirname
from ecode.checkpoint import CheckpointError, load_checkpoint
from ecode.config import compose
from ecode.runner import run
from tests.cli import ROOT, cli

# HyperBand with per-design policies: one checkpoint per trial, 22 trials (M=9, eta=3), a few seconds.
SEARCH = [
    "env=acrobot",
    "scheduler=hyperband",
    "scheduler.search.max_resource=9",
    "ppo.num_envs=2",
    "ppo.frames_per_batch=64",
    "ppo.min_steps_per_env=32",
    "ppo.minibatch_size=32",
    "ppo.epochs=1",
    "budget.total_steps=5000",
    "final_eval_episodes=2",
    "progress=false",
]
SETTINGS = settings_dirname(SEARCH)  # what the CLI's runs of SEARCH record as their settings
VOLATILE = {"wall_time_s", "update_time_s", "search_wall_time_s"}


@pytest.fixture(autouse=True)
def _keep_torch_threads():
    threads = torch.get_num_threads()  # run() sets cfg.torch_threads for the process
    yield
    torch.set_num_threads(threads)


def outcome(run_dir: Path) -> tuple[list[dict], dict]:
    """trials.jsonl and summary.json without their wall times."""
    trials = [json.loads(line) for line in (run_dir / "trials.jsonl").read_text().splitlines()]
    summary = json.loads((run_dir / "summary.json").read_text())
    strip = lambda d: {k: v for k, v in d.items() if k not in VOLATILE}  # noqa: E731
    return [strip(t) for t in trials], strip(summary)


def completed_trials(run_dir: Path) -> int:
    path = run_dir / "trials.jsonl"
    return len(path.read_text().splitlines()) if path.exists() else 0


@pytest.fixture(scope="module")
def reference_dir(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("uninterrupted")
    out = cli(*SEARCH, f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    return run_dir


@pytest.fixture(scope="module")
def reference(reference_dir) -> tuple[list[dict], dict]:
    return outcome(reference_dir)


def test_killed_and_resumed_runs_end_identical(reference, tmp_path):
    trials, summary = reference
    assert len(trials) == 22 and summary["n_trials"] == 22
    rng = random.Random(0)
    interruptions = []
    # SIGKILL twice and SIGINT once, each at a random moment after a further trial completed
    for sig, after in ((signal.SIGKILL, 2), (signal.SIGKILL, 9), (signal.SIGINT, 15)):
        proc = subprocess.Popen(
            [sys.executable, "-m", "ecode.train", *SEARCH, f"hydra.run.dir={tmp_path}"],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 120
        while completed_trials(tmp_path) < after and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(rng.uniform(0, 0.02))
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        interruptions.append((sig, proc.returncode, completed_trials(tmp_path)))
        if sig == signal.SIGINT and proc.returncode == 130:
            assert "interrupted" in err and "resume" in err and "Traceback" not in err
    # every interruption happened mid-run, after some trials were checkpointed
    assert all(0 < done < 22 for _, _, done in interruptions), interruptions
    assert [rc for _, rc, _ in interruptions][:2] == [-signal.SIGKILL] * 2
    out = cli(*SEARCH, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    assert "resuming" in out.stdout + out.stderr
    resumed_trials, resumed_summary = outcome(tmp_path)
    assert resumed_trials == trials
    assert resumed_summary == summary


def test_resume_option_continues_a_run_with_its_own_config(reference, tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "ecode.train", *SEARCH, f"hydra.run.dir={tmp_path}"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    while completed_trials(tmp_path) < 3 and proc.poll() is None:
        time.sleep(0.005)
    proc.kill()
    proc.communicate()
    out = cli(f"resume={tmp_path}", "progress=false")  # no other overrides: the checkpoint's config
    assert out.returncode == 0, out.stderr
    assert outcome(tmp_path) == reference


def _config():
    return compose([*SEARCH, "logger="])


def test_a_failed_checkpoint_write_keeps_the_previous_checkpoint(reference, tmp_path, monkeypatch):
    cfg = _config()
    real_save, calls = torch.save, []

    def full_disk_on_the_fifth_write(obj, f, *args, **kwargs):
        calls.append(1)
        if len(calls) == 5:  # the run's start, then one after each trial: the fourth trial's
            f.write(b"partial")
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_save(obj, f, *args, **kwargs)

    monkeypatch.setattr(ecode.checkpoint.torch, "save", full_disk_on_the_fifth_write)
    with pytest.raises(CheckpointError, match="No space left on device.*previous checkpoint is intact"):
        run(cfg, tmp_path, settings=SETTINGS)
    assert load_checkpoint(tmp_path / "checkpoint.pt")["ledger"]["n_trials"] == 3
    assert not list(tmp_path.glob(".*.tmp"))
    monkeypatch.setattr(ecode.checkpoint.torch, "save", real_save)
    run(cfg, tmp_path, settings=SETTINGS)  # resumes after trial 3
    assert outcome(tmp_path) == reference


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_a_corrupt_checkpoint_is_refused(reference_dir, tmp_path, damage):
    data = (reference_dir / "checkpoint.pt").read_bytes()
    path = tmp_path / "checkpoint.pt"
    path.write_bytes({"truncate": data[: len(data) // 2], "garbage": b"not a checkpoint", "empty": b""}[damage])
    out = cli(*SEARCH, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "corrupt or truncated" in lines[0] and "refusing to start over" in lines[0]
    assert path.read_bytes() != data  # left as it was found, for the user to inspect


def test_a_run_from_before_a_setting_existed_resumes_with_a_warning(reference, tmp_path, caplog):
    cfg = _config()
    run_dir = tmp_path / "old"
    with pytest.raises(KeyboardInterrupt), _stop_after_trials(3):
        run(cfg, run_dir, settings=SETTINGS)
    saved = load_checkpoint(run_dir / "checkpoint.pt")
    del saved["config"]["ppo"]["compile"]  # as written by an ecode without ppo.compile
    ecode.checkpoint.save_checkpoint(run_dir / "checkpoint.pt", saved)
    with caplog.at_level("WARNING", logger="ecode"):
        run(cfg, run_dir, settings=SETTINGS)
    assert "started before these settings existed; resuming with ppo.compile=False" in caplog.text
    assert outcome(run_dir) == reference
    saved["config"]["ppo"]["lr"] = 0.5  # a setting that differs is still refused
    saved["config"]["ppo"]["compile"] = False
    ecode.checkpoint.save_checkpoint(run_dir / "checkpoint.pt", saved)
    with pytest.raises(CheckpointError, match="ppo.lr: 0.5 -> 0.001"):
        run(cfg, run_dir, settings=SETTINGS)


def test_a_run_resumes_with_another_physics_thread_count(tmp_path, caplog):
    overrides = [
        "env=hopper",
        "scheduler=random_search",
        "scheduler.search.n_trials=2",
        "ppo.num_envs=2",
        "ppo.frames_per_batch=64",
        "ppo.min_steps_per_env=32",
        "ppo.minibatch_size=32",
        "ppo.epochs=1",
        "ppo.compile=false",
        "budget.total_steps=256",
        "final_eval_episodes=1",
        "progress=false",
        "logger=",
    ]
    cfg = compose([*overrides, "env.nthread=2"])
    resumed = compose([*overrides, "env.nthread=1"])
    reference = run(cfg, tmp_path / "reference")
    with pytest.raises(KeyboardInterrupt), _stop_after_trials(1):
        run(cfg, tmp_path / "run")
    with caplog.at_level("INFO", logger="ecode"):
        summary = run(resumed, tmp_path / "run")
    assert "with other speed or evaluation settings (env.nthread: 2 -> 1)" in caplog.text
    strip = lambda d: {k: v for k, v in d.items() if k not in VOLATILE}  # noqa: E731
    assert strip(summary) == strip(reference)  # the thread count changes no number


def test_a_finished_run_resumed_with_another_final_policy_is_evaluated_again_under_it(reference_dir, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(reference_dir, run_dir)
    saved = load_checkpoint(run_dir / "checkpoint.pt")

    def kept_is(weights: dict) -> bool:
        kept = torch.load(run_dir / "best_policy.pt")["actor"]
        return all(torch.equal(kept[name], weights["actor"][name]) for name in kept)

    assert kept_is(saved["best_weights"])
    out = cli(*SEARCH, "final_policy=latest", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    assert "other speed or evaluation settings (final_policy: best -> latest)" in out.stdout + out.stderr
    trials, summary = outcome(run_dir)
    assert trials == outcome(reference_dir)[0] and summary["final_policy"] == "latest"
    assert kept_is(saved["latest_weights"])
    out = cli(*SEARCH, f"hydra.run.dir={run_dir}")  # and back: the run's own numbers again
    assert out.returncode == 0, out.stderr
    assert outcome(run_dir) == outcome(reference_dir) and kept_is(saved["best_weights"])


def test_a_checkpoint_from_before_the_latest_policy_was_kept_gives_it_where_its_journal_tells_it(
    reference_dir, tmp_path
):
    shutil.copytree(reference_dir, tmp_path / "run")
    saved = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    del saved["latest_weights"]  # as written by an ecode that kept only the best trial's policy
    ecode.checkpoint.save_checkpoint(tmp_path / "run" / "checkpoint.pt", saved)
    out = cli(*SEARCH, "final_policy=latest", f"hydra.run.dir={tmp_path / 'run'}")  # per-design: its own policy
    assert out.returncode == 0, out.stderr
    trials, summary = outcome(tmp_path / "run")
    assert summary["final_policy"] == "latest"
    best = next(t["config_id"] for t in trials if t["trial_id"] == summary["best_trial"])
    kept = torch.load(tmp_path / "run" / "best_policy.pt")["actor"]
    assert all(torch.equal(kept[name], saved["trainer"]["policies"][best]["actor"][name]) for name in kept)


def test_the_latest_policy_of_an_older_shared_run_is_known_only_if_nothing_trained_after_the_best_design():
    from types import SimpleNamespace

    from ecode.runner import SearchState, latest_of_older_run

    def journal(*spans):  # (config_id, first, end) of each trial, trial ids in order
        return [{"trial_id": i, "config_id": c, "ppo_iterations": [a, b]} for i, (c, a, b) in enumerate(spans)]

    best = SimpleNamespace(trial_id=0, config_id=7, design=(1.0,))
    scheduler = SimpleNamespace(best=lambda: (best, 1.0))
    trainer = SimpleNamespace(policy_mode="shared", weights=lambda design, key: {"current": key})
    state = lambda spans: SearchState(journal=journal(*spans), best_weights={"best": 0})  # noqa: E731
    assert latest_of_older_run(state([(7, 0, 2), (8, 2, 4)]), scheduler, trainer) == {"best": 0}  # never again
    assert latest_of_older_run(state([(7, 0, 2), (8, 2, 4), (7, 4, 6)]), scheduler, trainer) == {"current": 7}
    assert latest_of_older_run(state([(7, 0, 2), (7, 2, 4), (8, 4, 6)]), scheduler, trainer) is None
    trainer.policy_mode = "per_design"  # its own policy trains on its own trials alone
    assert latest_of_older_run(state([(7, 0, 2), (7, 2, 4), (8, 4, 6)]), scheduler, trainer) == {"current": 7}


@contextlib.contextmanager
def _stop_after_trials(n: int):
    """Raises KeyboardInterrupt in the run loop once ``n`` checkpoints are written."""
    real, calls = ecode.checkpoint.save_checkpoint, []

    def save_then_maybe_stop(*args, **kwargs):
        real(*args, **kwargs)
        calls.append(1)
        if len(calls) == n:
            raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(ecode.runner, "save_checkpoint", save_then_maybe_stop)
        yield


# ECoDe on Hopper, collecting in its own process as Hopper does by default: the first rung trains two designs
# together for 9 PPO iterations, then three for 3, then one for 9.
LONG_RUNG = [
    "env=hopper",
    "scheduler=ecode",
    "scheduler.search.max_resource=3",
    "ppo.num_envs=4",
    "ppo.frames_per_batch=256",
    "ppo.min_steps_per_env=64",
    "ppo.minibatch_size=128",
    "ppo.epochs=1",
    "ppo.compile=false",
    "budget.total_steps=10000",
    "final_eval_episodes=2",
    "env.nthread=1",
    "progress=false",
    "logger=",
]


def group_progress(run_dir: Path) -> int | None:
    """The env steps the checkpoint's trial group in progress had done, None when it holds none."""
    try:
        saved = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    except (FileNotFoundError, RuntimeError, EOFError):
        return None
    return saved["rung"]["frames"] if "rung" in saved else None


def kill_inside_a_group(run_dir: Path, trials_done: int, frames: int) -> int:
    """Starts the run and SIGKILLs it once ``trials_done`` trials are done and the group in progress has
    checkpointed ``frames`` env steps; returns the checkpointed steps."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "ecode.train", *LONG_RUNG, "checkpoint_interval_s=0", f"hydra.run.dir={run_dir}"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline, seen = time.monotonic() + 300, []
    while proc.poll() is None and time.monotonic() < deadline:
        seen.append((completed_trials(run_dir), group_progress(run_dir)))
        if seen[-1][0] == trials_done and seen[-1][1] is not None and seen[-1][1] >= frames:
            break
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    kept = group_progress(run_dir)
    assert completed_trials(run_dir) == trials_done and kept is not None, f"the kill missed the trial group: {seen}"
    return kept


def test_a_kill_inside_a_long_rung_loses_at_most_one_iteration_and_the_run_ends_the_same(tmp_path):
    reference_dir = tmp_path / "uninterrupted"
    out = cli(*LONG_RUNG, "checkpoint_interval_s=1000", f"hydra.run.dir={reference_dir}")  # no progress checkpoints
    assert out.returncode == 0, out.stderr
    run_dir = tmp_path / "killed"
    # inside the first rung, after at least 4 of its 9 iterations (two designs, 2 x 4 sub-envs x 32 steps each);
    # kills between rungs and repeated kills are test_killed_and_resumed_runs_end_identical's
    kept = kill_inside_a_group(run_dir, 0, frames=4 * 512)
    assert kept >= 4 * 512
    out = cli(*LONG_RUNG, "checkpoint_interval_s=0", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    assert f"the trials in progress go on after {kept} of their env steps" in out.stdout + out.stderr
    assert outcome(run_dir) == outcome(reference_dir)


def test_a_run_into_a_directory_another_run_holds_stops_before_it_writes(tmp_path):
    with ecode.runner.run_dir_lock(tmp_path):
        with pytest.raises(ecode.runner.RunDirInUseError, match="is in use by another run"):
            run(_config(), tmp_path)
        assert sorted(p.name for p in tmp_path.iterdir()) == [".lock"]  # no checkpoint, no journal
        out = cli(f"hydra.run.dir={tmp_path}", *SEARCH)  # the CLI: one line, exit status 2
    expected = f"ecode: error: {tmp_path} is in use by another run (pid {os.getpid()}): wait for it to end"
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [f"{expected}, or give this run another directory"]
    assert not (tmp_path / "checkpoint.pt").exists() and not (tmp_path / "trials.jsonl").exists()
