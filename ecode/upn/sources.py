"""Batch sources: the ways a trial's batches are collected, behind one interface.

This is the ``collect_rollouts`` of Stable-Baselines3's split of PPO. A source
yields each batch of a trial group together with the call that runs that
batch's PPO update, so that a source which collects in the background can start
the next batch before the update runs:

* :class:`InProcessSource`: ecode's :class:`~ecode.upn.FastCollector` in this process;
* :class:`TorchRLSource`: TorchRL's ``Collector``, for envs the fast collector cannot drive;
* :class:`OverlappedSource`: a :class:`~ecode.upn.overlap.CollectorProcess` collecting batch
  ``j+1`` while batch ``j``'s update runs here (``ppo.overlap``).

Every source is closed with :meth:`BatchSource.close`, also after a failure.
Between batches, :meth:`BatchSource.snapshot` records where a source stands, and
:meth:`BatchSource.restore` makes a new source of the same trial group go on from
there, so that a run checkpointed inside a trial resumes exactly.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import Collector

from ecode.upn.collector import FastCollector
from ecode.upn.overlap import CollectorProcess
from ecode.upn.ppo import PPOPolicy

__all__ = ["BatchSource", "InProcessSource", "OverlappedSource", "TorchRLSource", "refresh_schedule"]

#: the call that runs a batch's PPO update: returns the last minibatch's loss terms and the skipped steps
Update = Callable[[], tuple[dict[str, float], int]]


class BatchSource:
    """Yields ``(batch, update)`` for each PPO iteration of a trial group; :meth:`close` frees what it holds."""

    def __iter__(self) -> Iterator[tuple[TensorDictBase, Update]]:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def snapshot(self) -> dict | None:
        """Where the source stands after the batches it yielded (their updates run), or None when it cannot
        say: then the trial group is checkpointed only when it ends."""
        return None

    def restore(self, snapshot: dict) -> None:
        """Goes on from :meth:`snapshot`'s state: iterating yields the batches after it."""
        raise NotImplementedError(f"{type(self).__name__} cannot restore a snapshot")


class InProcessSource(BatchSource):
    """Collects with :class:`~ecode.upn.FastCollector` on ``env`` in this process, then updates ``policy``.

    ``collect`` holds FastCollector's keyword arguments (``rollout_length``, ``iterations``,
    ``reward_scale``, ``first_cut``).

    Examples:
        >>> from ecode.envs import make_env
        >>> from ecode.upn import PPOConfig, PPOPolicy, make_upn
        >>> env = make_env("cartpole", num_envs=4, seed=0)
        >>> policy = PPOPolicy(*make_upn(env.observation_spec, env.action_spec), PPOConfig(epochs=1))
        >>> source = InProcessSource(env, policy, rollout_length=8, iterations=2)
        >>> [(data.shape, update()[1]) for data, update in source]
        [(torch.Size([4, 8]), 0), (torch.Size([4, 8]), 0)]
        >>> source.close()
    """

    def __init__(self, env, policy: PPOPolicy, **collect):
        self.env, self.policy = env, policy
        self.collector = FastCollector(env, policy.actor, **collect)

    def __iter__(self) -> Iterator[tuple[TensorDictBase, Update]]:
        for data in self.collector:
            yield data, functools.partial(self.policy.update, data)

    def snapshot(self) -> dict:
        return {"collector": self.collector.snapshot()}

    def restore(self, snapshot: dict) -> None:
        self.collector.restore(snapshot["collector"])

    def close(self) -> None:
        self.env.close()


class TorchRLSource(BatchSource):
    """Collects with TorchRL's ``Collector`` on ``env`` (with the trainer's transforms), then updates ``policy``."""

    def __init__(self, env, policy: PPOPolicy, *, frames_per_batch: int, iterations: int):
        self.env, self.policy = env, policy
        self.collector = Collector(
            env,
            policy.actor,
            frames_per_batch=frames_per_batch,
            total_frames=iterations * frames_per_batch,
            auto_register_policy_transforms=False,
            trust_policy=True,
            track_traj_ids=False,  # unused here, and a fifth of the collector's per-step cost
        )

    def __iter__(self) -> Iterator[tuple[TensorDictBase, Update]]:
        for data in self.collector:
            yield data, functools.partial(self.policy.update, data)

    def close(self) -> None:
        self.collector.shutdown()
        self.env.close()


def refresh_schedule(epochs: int, rollout_length: int) -> dict[int, int]:
    """``ppo.overlap_refresh``'s schedule: ``{epoch e: rollout step}``, the weights after ``e`` of the update's
    ``E`` epochs acting from step ``ceil(e * T / E)`` of the next batch's ``T`` (the epochs whose step falls
    inside the rollout).

    Examples:
        >>> refresh_schedule(4, 10)
        {1: 3, 2: 5, 3: 8}
    """
    steps = {e: -(-e * rollout_length // epochs) for e in range(1, epochs)}
    return {e: t for e, t in steps.items() if t < rollout_length}


class OverlappedSource(BatchSource):
    """Yields each batch from a :class:`~ecode.upn.overlap.CollectorProcess` with the call that runs its update.

    The worker must have been opened on the trial's env. Batch ``j+1`` is asked
    for before update ``j`` runs, with the weights from before it (those that
    collected batch ``j``'s successor in sequential PPO are one update newer)
    and with torch's generator state after update ``j``'s shuffles; both
    processes go on from that state, and this one continues from where the
    collection left it. With ``refresh`` update ``j`` also sends the weights
    after each of its epochs, due at the rollout steps :func:`refresh_schedule`
    fixes. So the numbers depend on the seed alone, not on which process
    finishes first.
    """

    def __init__(
        self,
        worker: CollectorProcess,
        policy: PPOPolicy,
        *,
        iterations: int,
        rollout_length: int,
        refresh: bool = False,
    ):
        self.worker, self.policy, self.iterations = worker, policy, iterations
        self.due = refresh_schedule(policy.config.epochs, rollout_length) if refresh else {}
        self._next = 0  # the next batch to yield
        self._ready: tuple | None = None  # that batch and its generator state, when already received

    def _refresh(self, epoch: int) -> None:
        if epoch in self.due:
            self.worker.refresh(self.policy.actor)

    def __iter__(self) -> Iterator[tuple[TensorDictBase, Update]]:
        worker, policy, epochs = self.worker, self.policy, self.policy.config.epochs
        after_epoch = self._refresh if self.due else None
        if self._next == 0:
            worker.submit(policy.actor.state_dict(), torch.get_rng_state())
        for j in range(self._next, self.iterations):
            data, rng = self._ready if self._ready is not None else worker.result()
            self._ready = None
            torch.set_rng_state(rng)
            shuffles = [torch.randperm(data.numel()) for _ in range(epochs)]
            last = j + 1 == self.iterations
            if not last:
                worker.submit(policy.actor.state_dict(), torch.get_rng_state(), list(self.due.values()))
            self._next = j + 1
            yield data, functools.partial(policy.update, data, shuffles, after_epoch=None if last else after_epoch)

    def snapshot(self) -> dict:
        """Waits for the batch being collected (the next to yield) and takes it into the snapshot, with the
        worker's collector state after it."""
        if self._ready is None and self._next < self.iterations:
            self._ready = self.worker.result()
        ready = None
        if self._ready is not None:
            data, rng = self._ready
            ready = {"batch": data.to_dict(), "batch_size": list(data.batch_size), "rng": rng}
        return {"next": self._next, "ready": ready, "collector": self.worker.snapshot()}

    def restore(self, snapshot: dict) -> None:
        self.worker.restore(snapshot["collector"])
        self._next, ready = int(snapshot["next"]), snapshot["ready"]
        if ready is not None:
            self._ready = (TensorDict(ready["batch"], batch_size=ready["batch_size"]), ready["rng"])

    def close(self) -> None:
        self.worker.close_trial()  # after any collection still running
