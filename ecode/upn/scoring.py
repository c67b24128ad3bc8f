"""How a trial is scored: which of its episodes count, and their mean.

A trial trains one design for a fixed number of env steps in ``num_envs``
sub-envs at once. :class:`EpisodeLog` follows the episodes of every design of a
trial group through its batches; :func:`score_trial` picks the returns that
score a design under ``ppo.score``:

* ``"train"``: the last ``score_episodes`` training episodes to end;
* ``"train_started"``: the last ``score_episodes`` to *start* among those that
  started at least an episode limit before the trial's end (:func:`episodes_with_room`);
* ``"eval"``: deterministic episodes after training, which the trainer plays.

A design with no finished episode is scored by the returns so far of the
episodes still running at the trial's end (:func:`running_returns`).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase

from ecode.upn.config import SCORE_MODES

__all__ = ["SCORE_MODES", "EpisodeLog", "episodes_with_room", "finished_episodes", "running_returns", "score_trial"]

#: ``(start step, return)`` of one finished episode, steps counted from the trial's start
Episode = tuple[int, float]


def finished_episodes(
    data: TensorDictBase, starts: list[int], offset: int, cuts: torch.Tensor | None = None
) -> list[Episode]:
    """``(start step, return)`` of the episodes that ended in a batch of shape ``[env, time]``, in time order.

    Steps count from the trial's start; ``offset`` is the batch's first step and ``starts[e]`` the step sub-env
    ``e``'s running episode started at, updated here as episodes end. A first episode that ended unterminated
    after exactly ``cuts[e]`` steps was cut short (``ppo.stagger``) and is left out.

    Examples:
        >>> from tensordict import TensorDict
        >>> done = torch.tensor([[False, True, False]]).unsqueeze(-1)
        >>> data = TensorDict({"next": {"done": done, "terminated": done,
        ...                             "episode_reward": torch.tensor([[1.0, 2.0, 1.0]]).unsqueeze(-1)}}, [1, 3])
        >>> starts = [0]
        >>> finished_episodes(data, starts, offset=0), starts
        ([(0, 2.0)], [2])
    """
    done = data["next", "done"].reshape(data.shape).transpose(0, 1)  # [time, env]
    returns = data["next", "episode_reward"].reshape(data.shape).transpose(0, 1)[done].tolist()
    terminated = data["next", "terminated"].reshape(data.shape).transpose(0, 1)[done].tolist()
    cuts = None if cuts is None else cuts.tolist()
    episodes = []
    for (t, e), r, ended in zip(done.nonzero().tolist(), returns, terminated):  # time-major: in order
        end = offset + t + 1
        if not (cuts is not None and starts[e] == 0 and end == cuts[e] and not ended):
            episodes.append((starts[e], r))
        starts[e] = end
    return episodes


def episodes_with_room(episodes: Sequence[Episode], latest_start: int, n: int) -> list[float]:
    """Returns of the ``n`` episodes that started last among those that started by ``latest_start`` (and of all
    that started at the same step as the ``n``-th of them: ties are not broken by anything an episode did).

    With ``latest_start`` an episode limit before the trial's end, each of these episodes finished whatever its
    length, and which are chosen depends on when they started (on the episodes before them), not on how they went.
    The last ``n`` episodes to *finish* are not so chosen: sub-envs reset together at a trial's start, so the
    episodes that reach the time limit end together, and a trial that ends soon after such a burst is scored
    mostly by its time-limit episodes.

    Examples:
        >>> episodes_with_room([(0, 1.0), (5, 2.0), (5, 3.0), (9, 4.0)], latest_start=6, n=1)
        [2.0, 3.0]
    """
    eligible = [(start, r) for start, r in episodes if start <= latest_start]
    if not eligible:
        return []
    cut = sorted(start for start, _ in eligible)[-n:][0]
    return [r for start, r in eligible if start >= cut]


def running_returns(data: TensorDictBase) -> list[float]:
    """Returns so far of the episodes still running at the end of a batch of shape ``[env, time]``."""
    return data["next", "episode_reward"][..., -1, 0].reshape(-1).tolist()


def score_trial(
    mode: str,
    episodes: Sequence[Episode],
    *,
    n: int,
    latest_start: int,
    running: Sequence[float] = (),
    evaluated: Sequence[float] | None = None,
) -> list[float]:
    """The returns that score one design's trial under ``ppo.score=mode``; the score is their mean.

    Args:
        mode: one of :data:`SCORE_MODES`.
        episodes: the design's finished training episodes, in the order they ended.
        n: ``ppo.score_episodes``.
        latest_start: for ``"train_started"``, the last step an episode may start at and still have room to
            finish (the trial's length less an episode limit); a trial shorter than that is scored as ``"train"``.
        running: returns so far of the episodes still running, used when no episode finished.
        evaluated: for ``"eval"``, the returns of the deterministic evaluation episodes.

    Examples:
        >>> score_trial("train", [(0, 1.0), (0, 2.0), (3, 5.0)], n=2, latest_start=0)
        [2.0, 5.0]
        >>> score_trial("train_started", [(0, 1.0), (0, 2.0), (3, 5.0)], n=1, latest_start=1)
        [1.0, 2.0]
        >>> score_trial("train", [], n=2, latest_start=0, running=[0.5])
        [0.5]
    """
    if mode not in SCORE_MODES:
        raise ValueError(f"ppo.score={mode!r} is invalid: choose from {', '.join(SCORE_MODES)}")
    if mode == "eval":
        if evaluated is None:
            raise ValueError("ppo.score=eval scores a trial by its evaluation episodes: pass evaluated=[...]")
        return [float(r) for r in evaluated]
    scored = episodes_with_room(episodes, latest_start, n) if mode == "train_started" else []
    scored = scored or [r for _, r in episodes[-n:]] or list(running)
    return [float(r) for r in scored]


class EpisodeLog:
    """The finished episodes of each design of a trial group, batch by batch.

    A group trains ``k`` designs in ``k * num_envs`` sub-envs, design ``j`` in
    sub-envs ``[j * num_envs, (j + 1) * num_envs)``, every batch
    ``rollout_length`` steps of each. ``cuts`` are ``ppo.stagger``'s first-episode
    cuts, one per sub-env (see :func:`finished_episodes`).

    Examples:
        >>> from tensordict import TensorDict
        >>> log = EpisodeLog(k=2, num_envs=1, rollout_length=2)
        >>> done = torch.tensor([[True, False], [False, False]]).unsqueeze(-1)
        >>> batch = TensorDict({"next": {"done": done, "terminated": done,
        ...                              "episode_reward": torch.ones(2, 2, 1)}}, [2, 2])
        >>> log.record(batch)
        [1.0]
        >>> log.episodes, log.batches
        ([[(0, 1.0)], []], 1)
    """

    def __init__(self, k: int, num_envs: int, rollout_length: int, cuts: torch.Tensor | None = None):
        self.k, self.num_envs, self.rollout_length, self.cuts = k, num_envs, rollout_length, cuts
        self.episodes: list[list[Episode]] = [[] for _ in range(k)]
        self._starts = [[0] * num_envs for _ in range(k)]  # the step each sub-env's running episode started at
        self.batches = 0
        self.last_returns: list[list[float]] | None = None  # returns so far at the last batch's end, by design

    def record(self, data: TensorDictBase) -> list[float]:
        """Adds the episodes that ended in ``data`` (``[k * num_envs, rollout_length]``); returns their returns,
        design by design."""
        groups = data.view(self.k, self.num_envs, self.rollout_length)
        offset = self.batches * self.rollout_length
        finished = []
        for j in range(self.k):
            cuts = None if self.cuts is None else self.cuts[j * self.num_envs : (j + 1) * self.num_envs]
            episodes = finished_episodes(groups[j], self._starts[j], offset, cuts)
            self.episodes[j].extend(episodes)
            finished.extend(r for _, r in episodes)
        self.batches += 1
        self.last_returns = [running_returns(groups[j]) for j in range(self.k)]
        return finished

    def running(self, j: int) -> list[float]:
        """Returns so far of design ``j``'s episodes running at the end of the last batch."""
        return [] if self.last_returns is None else list(self.last_returns[j])

    def state_dict(self) -> dict:
        """What the log holds after its batches (a trial checkpointed in its course resumes with it)."""
        return {
            "episodes": [list(e) for e in self.episodes],
            "starts": [list(s) for s in self._starts],
            "batches": self.batches,
            "last_returns": self.last_returns,
        }

    def load_state_dict(self, state: dict) -> None:
        self.episodes = [list(e) for e in state["episodes"]]
        self._starts = [list(s) for s in state["starts"]]
        self.batches = int(state["batches"])
        self.last_returns = state["last_returns"]
