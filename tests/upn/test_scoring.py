"""ecode.upn.scoring: which episodes score a trial."""

import pytest
import torch
from tensordict import TensorDict

from ecode.upn.scoring import EpisodeLog, episodes_with_room, finished_episodes, score_trial


def _batch(done, reward, terminated=None):
    """A collected batch of shape [env, time] with the keys the score reads."""
    done = torch.tensor(done, dtype=torch.bool).unsqueeze(-1)
    reward = torch.tensor(reward, dtype=torch.float32).unsqueeze(-1)
    terminated = torch.zeros_like(done) if terminated is None else torch.tensor(terminated).bool().unsqueeze(-1)
    return TensorDict(
        {"next": {"done": done, "episode_reward": reward, "terminated": terminated}}, batch_size=done.shape[:2]
    )


def test_finished_episodes_know_the_step_they_started_at_across_batches():
    starts = [0, 0]
    first = finished_episodes(_batch([[0, 1, 0], [0, 0, 0]], [[1, 2, 1], [1, 2, 3]]), starts, offset=0)
    assert first == [(0, 2.0)] and starts == [2, 0]
    second = finished_episodes(_batch([[1, 0, 1], [0, 1, 0]], [[5, 1, 7], [4, 9, 1]]), starts, offset=3)
    # time order: env 0 ends at step 3 (started at 2), env 1 at step 4 (started at 0), env 0 at step 5 (at 4)
    assert second == [(2, 5.0), (0, 9.0), (4, 7.0)] and starts == [6, 5]


def test_finished_episodes_leave_out_first_episodes_cut_short_by_stagger():
    starts = [0, 0, 0]
    cuts = torch.tensor([2, 2, 0])  # envs 0 and 1 cut after 2 steps; env 1 terminated then anyway
    episodes = finished_episodes(
        _batch(
            [[0, 1, 0, 0, 1], [0, 1, 0, 0, 0], [0, 1, 0, 0, 0]],
            [[1, 2, 1, 2, 3], [1, 2, 1, 1, 1], [1, 2, 1, 1, 1]],
            terminated=[[0] * 5, [0, 1, 0, 0, 0], [0] * 5],
        ),
        starts,
        0,
        cuts,
    )
    # env 0's cut episode is left out, its second (same length, not its first) kept; env 2 had no cut
    assert episodes == [(0, 2.0), (0, 2.0), (2, 3.0)] and starts == [5, 2, 2]


def test_train_started_scores_the_last_episodes_to_start_with_room_to_finish():
    episodes = [(0, 10.0), (0, 30.0), (0, 20.0), (40, 1.0), (55, 2.0), (61, 99.0)]
    assert episodes_with_room(episodes, latest_start=60, n=2) == [1.0, 2.0]  # 61 started too late to be sure to end
    assert sorted(episodes_with_room(episodes, latest_start=30, n=1)) == [10.0, 20.0, 30.0]  # ties all count
    assert episodes_with_room(episodes, latest_start=-1, n=3) == []


def test_score_trial_falls_back_to_the_last_to_end_then_to_running_episodes():
    episodes = [(0, 1.0), (0, 2.0), (50, 3.0)]
    assert score_trial("train", episodes, n=2, latest_start=100) == [2.0, 3.0]
    # no episode started with room: train_started scores as train does
    assert score_trial("train_started", episodes, n=2, latest_start=-1) == [2.0, 3.0]
    assert score_trial("train_started", episodes, n=1, latest_start=10) == [1.0, 2.0]
    assert score_trial("train", [], n=2, latest_start=0, running=[4.0, 6.0]) == [4.0, 6.0]
    assert score_trial("eval", episodes, n=2, latest_start=0, evaluated=[7.0]) == [7.0]


def test_score_trial_names_a_bad_mode_and_a_missing_evaluation():
    with pytest.raises(ValueError, match="ppo.score='last' is invalid: choose from train, train_started, eval"):
        score_trial("last", [], n=1, latest_start=0)
    with pytest.raises(ValueError, match="pass evaluated="):
        score_trial("eval", [], n=1, latest_start=0)


def test_episode_log_splits_a_group_batch_by_design_and_counts_steps_across_batches():
    log = EpisodeLog(k=2, num_envs=2, rollout_length=3)
    # sub-envs 0, 1 are design 0; 2, 3 design 1
    first = _batch([[0, 1, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0]], [[1, 2, 1], [1, 2, 3], [4, 1, 1], [1, 1, 1]])
    assert log.record(first) == [2.0, 4.0]  # design by design
    second = _batch([[0, 0, 1], [0, 0, 0], [0, 0, 0], [0, 1, 0]], [[1, 1, 9], [1, 1, 8], [1, 1, 1], [1, 5, 1]])
    assert log.record(second) == [9.0, 5.0]
    assert log.episodes == [[(0, 2.0), (2, 9.0)], [(0, 4.0), (0, 5.0)]]
    assert log.batches == 2 and log.running(0) == [9.0, 8.0] and log.running(1) == [1.0, 1.0]
