"""The run loop's final evaluation: the returns it records under each kept policy."""

from types import SimpleNamespace

import pytest
import torch
from omegaconf import OmegaConf

from ecode.runner import SearchState, final_returns_by_policy


def weights(value: float) -> dict:
    return {"actor": {"w": torch.tensor([value])}, "critic": {"w": torch.tensor([0.0])}}


class Trainer:
    """Plays a policy to the returns ``[w, w]`` of its actor's weight, and records each call."""

    def __init__(self):
        self.calls = []

    def evaluate(self, design, episodes, key=None, weights=None, same_starts=False):
        self.calls.append({"weights": weights, "same_starts": same_starts, "episodes": episodes})
        return [float(weights["actor"]["w"])] * episodes


SCHEDULER = SimpleNamespace(best=lambda: (SimpleNamespace(design=(1.0,), config_id=3), 1.0))


def record(final_policy: str, best: dict | None, latest: dict | None, final: list[float]):
    cfg = OmegaConf.create({"final_policy": final_policy, "final_eval_episodes": 2})
    trainer = Trainer()
    state = SearchState(best_weights=best, latest_weights=latest)
    return final_returns_by_policy(cfg, SCHEDULER, trainer, state, final), trainer.calls


@pytest.mark.parametrize("final_policy,other", [("best", "latest"), ("latest", "best")])
def test_the_other_policy_is_played_from_the_final_evaluations_start_states(final_policy, other):
    kept = {"best": weights(1.0), "latest": weights(2.0)}
    recorded, calls = record(final_policy, kept["best"], kept["latest"], [9.0, 9.0])
    assert recorded == {final_policy: [9.0, 9.0], other: [float(kept[other]["actor"]["w"])] * 2}
    assert [(c["weights"] is kept[other], c["same_starts"], c["episodes"]) for c in calls] == [(True, True, 2)]


def test_final_policy_last_plays_both_kept_policies():
    recorded, calls = record("last", weights(1.0), weights(2.0), [9.0, 9.0])
    assert recorded == {"best": [1.0, 1.0], "latest": [2.0, 2.0]} and all(c["same_starts"] for c in calls)


def test_equal_policies_share_the_final_return_without_playing_again():
    recorded, calls = record("best", weights(1.0), weights(1.0), [9.0, 9.0])
    assert recorded == {"best": [9.0, 9.0], "latest": [9.0, 9.0]} and calls == []
    recorded, calls = record("last", weights(1.0), weights(1.0), [9.0, 9.0])
    assert recorded == {"best": [1.0, 1.0], "latest": [1.0, 1.0]} and len(calls) == 1


@pytest.mark.parametrize("best,latest,final", [(weights(1.0), None, [9.0]), (weights(1.0), weights(2.0), [])])
def test_nothing_is_recorded_without_both_policies_or_a_final_return(best, latest, final):
    assert record("best", best, latest, final) == ({}, [])


def test_a_second_run_in_the_same_directory_stops_while_the_first_holds_it(tmp_path):
    import os
    import re

    from ecode.runner import RunDirInUseError, run_dir_lock

    with run_dir_lock(tmp_path):
        assert (tmp_path / ".lock").read_text() == str(os.getpid())
        message = re.escape(f"{tmp_path} is in use by another run (pid {os.getpid()})")
        with pytest.raises(RunDirInUseError, match=message):
            with run_dir_lock(tmp_path):
                pass
    with run_dir_lock(tmp_path):  # released when the first run ended
        pass


def test_the_heaps_free_pages_are_released_after_every_trial_group(tmp_path, monkeypatch):
    import json

    import ecode.runner
    from tests.cli import TINY, cli

    calls = []
    monkeypatch.setattr(ecode.runner, "release_free_memory", lambda: calls.append(1) or True)
    assert cli("env=cartpole", "scheduler=ecode", f"hydra.run.dir={tmp_path}", *TINY).returncode == 0
    trials = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    groups = {(t["bracket"], t["rung"]) for t in trials}  # the shared UPN trains each rung's trials together
    assert len(calls) == len(groups) > 1
