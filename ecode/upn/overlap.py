"""Collection in a second process, overlapped with the PPO update (``ppo.overlap``).

Sequential PPO leaves a core idle: on this 2-core machine a Hopper batch takes
as long to collect (one core of physics) as to learn from (one torch thread),
and each waits for the other. :class:`CollectorProcess` keeps a trial's env and
a copy of the actor in a worker process, so that batch ``j+1`` is collected
there while batch ``j``'s update runs here; batch ``j+1`` is collected with the
weights from before update ``j`` (one update stale), and PPO's ratio against
its logged log-probs corrects for that. With ``ppo.overlap_refresh`` the
worker takes update ``j``'s weights epoch by epoch as they are made, each at a
rollout step fixed in advance (epoch ``e`` of ``E`` at step ``ceil(e*T/E)`` of
``T``), so on average the batch lags half an update.

Why a process and not a thread, nor TorchRL's collectors: in a prototype (not
kept, so not a committed measurement) a collection thread beside the update
about doubled the update's cost on Hopper, as every small torch op hands the GIL
over, and made PPO slower than sequential; TorchRL's
``MultiaSyncCollector`` runs its collector ahead of the weights at its own
pace, with its per-step cost, and no fixed answer to which weights collected
which batch. Here each batch is asked for with the weights and the torch
generator state it is to be collected with, so a run's numbers do not depend
on the timing of the two processes.
"""

from __future__ import annotations

import os
import pickle
import socket
import subprocess
import sys
import weakref
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import torch

__all__ = ["CollectorProcess", "flat_parameters", "load_flat_parameters"]

STOP_TIMEOUT_S = 5.0  # how long close() waits for the worker to stop before it kills it
SEND_BUFFER_BYTES = 4 << 20  # the socket's send buffer (the kernel caps it at net.core.wmem_max)


class CollectorProcess:
    """A worker process that collects one trial's batches with :class:`~ecode.upn.FastCollector`.

    :meth:`open` builds the trial's env there (``env_fn(**env_kwargs)``, so
    ``env_fn`` must pickle, as a ``functools.partial`` of ``make_env`` does);
    :meth:`submit` starts the next batch with the given weights and torch
    generator state, :meth:`result` waits for it and returns
    ``(batch, generator state after it)``. Everything crosses by pickle (copies,
    never memory shared with the live weights). The process stops with
    :meth:`close`, when this object is collected, or when this process exits.

    Examples:
        >>> import functools
        >>> from ecode.envs import make_env
        >>> from ecode.upn import make_upn
        >>> env_fn = functools.partial(make_env, "cartpole")
        >>> probe = env_fn(num_envs=1)
        >>> actor, _ = make_upn(probe.observation_spec, probe.action_spec)
        >>> worker = CollectorProcess()
        >>> worker.open(env_fn, {"num_envs": 4, "seed": 0}, actor, rollout_length=8, iterations=1)
        >>> worker.submit(actor.state_dict(), torch.get_rng_state())
        >>> batch, rng = worker.result()
        >>> batch.shape
        torch.Size([4, 8])
        >>> worker.close()
    """

    def __init__(self):
        # A fresh interpreter (not multiprocessing's fork, which would copy this process's torch and
        # compile state, nor its spawn, which re-runs a script's unguarded __main__), on a socket pair.
        parent, child = socket.socketpair()
        # Room for a whole update's refreshes (ppo.overlap_refresh), so that sending one never waits for the
        # worker to read the last (Linux's default, 208 KiB, holds 5 of Hopper's 38 KiB).
        parent.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
        root = str(Path(__file__).resolve().parents[2])  # so that the worker imports this ecode
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
        self._process = subprocess.Popen(
            [sys.executable, "-m", "ecode.upn._collector_worker", str(child.fileno())],
            pass_fds=(child.fileno(),),
            env=env,
        )
        child.close()
        self._conn = Connection(parent.detach())
        self._pending = False
        self._owed = 0  # refreshes the pending batch still waits for (ppo.overlap_refresh)
        self._finalizer = weakref.finalize(self, _stop, self._conn, self._process)

    def _send(self, kind: str, args: Any = None) -> None:
        if self._pending:
            raise RuntimeError("CollectorProcess: a request is still pending; call result() first")
        request = pickle.dumps((kind, args))  # before anything is sent: a request that does not pickle sends nothing
        self._conn.send_bytes(request)
        self._pending = True

    def result(self) -> Any:
        """The pending request's value; raises what the worker raised."""
        if not self._pending:
            raise RuntimeError("CollectorProcess: no request is pending")
        if self._owed:  # the worker would wait for them, and this process for the worker
            raise RuntimeError(
                f"CollectorProcess: the pending batch still waits for {self._owed} refresh(es): "
                "send them with refresh(), or call settle()"
            )
        try:
            status, value = pickle.loads(self._conn.recv_bytes())
        except EOFError:
            raise RuntimeError(f"the collector process died (exit code {self._process.poll()})") from None
        finally:
            self._pending = False
        if status == "error":
            raise value
        return value

    def open(
        self,
        env_fn: Callable,
        env_kwargs: dict,
        actor: torch.nn.Module,
        *,
        rollout_length: int,
        iterations: int,
        reward_scale: float = 1.0,
        first_cut: torch.Tensor | None = None,
    ) -> None:
        """Builds a trial's env and collector in the worker (and closes the last one's)."""
        try:
            self._send(
                "open",
                (
                    env_fn,
                    env_kwargs,
                    actor,
                    {
                        "rollout_length": rollout_length,
                        "iterations": iterations,
                        "reward_scale": reward_scale,
                        "first_cut": first_cut,
                    },
                ),
            )
        except (pickle.PicklingError, AttributeError, TypeError) as err:  # the env factory (ours pickle)
            raise ValueError(
                f"ppo.overlap=true builds each trial's env in a collector process, so the env "
                f"factory must pickle (a functools.partial of a module-level function does): "
                f"{env_fn!r} does not ({err})"
            ) from None
        self.result()

    def snapshot(self) -> dict:
        """The worker's :meth:`~ecode.upn.FastCollector.snapshot` (no batch may be pending)."""
        self._send("snapshot")
        return self.result()

    def restore(self, snapshot: dict) -> None:
        """Continues the worker's trial from :meth:`snapshot`'s state (see :meth:`~ecode.upn.FastCollector.restore`)."""
        self._send("restore", snapshot)
        self.result()

    def submit(self, weights: dict, rng: torch.Tensor, refresh_steps: Sequence[int] = ()) -> None:
        """Starts collecting the next batch with the actor's ``weights``, from torch generator state ``rng``.

        With ``refresh_steps`` (rollout steps, ascending), the worker waits at each for the next weights sent
        with :meth:`refresh` and acts with them from that step on (``ppo.overlap_refresh``).
        """
        self._send("collect", (weights, rng, [int(t) for t in refresh_steps]))
        self._owed = len(refresh_steps)

    def refresh(self, actor: torch.nn.Module) -> None:
        """Sends the pending batch its next due weights, ``actor``'s parameters (see :meth:`submit`); does not wait.

        Only the parameters go, as one flat buffer: an update changes no buffer (the observation statistics
        are updated after it), and on Hopper a pickled state dict cost 1.17 ms a refresh to send and load,
        against 0.09 ms for this (nine refreshes per update)."""
        if not self._owed:
            raise RuntimeError("CollectorProcess: the pending batch waits for no refresh")
        self._conn.send_bytes(pickle.dumps(("weights", flat_parameters(actor))))
        self._owed -= 1

    def settle(self) -> None:
        """Waits out a pending request, dropping its result or error (after the trial was cut short); a batch
        still owed refreshes is told to finish without them."""
        if self._owed:
            self._conn.send_bytes(pickle.dumps(("abort", None)))
            self._owed = 0
        if self._pending:
            try:
                self.result()
            except Exception:
                pass

    def close_trial(self) -> None:
        """Closes the trial's env in the worker."""
        self.settle()
        self._send("close")
        self.result()

    def close(self) -> None:
        """Stops the worker process."""
        self._finalizer()


def flat_parameters(module: torch.nn.Module) -> bytes:
    """``module``'s parameters, in order, as one buffer of their common dtype (see :func:`load_flat_parameters`)."""
    params = [p.detach().reshape(-1) for p in module.parameters()]
    dtypes = {p.dtype for p in params}
    if len(dtypes) != 1:
        raise ValueError(
            f"ppo.overlap_refresh sends the actor's parameters as one buffer, so they must share "
            f"one dtype: they have {sorted(map(str, dtypes))}"
        )
    return torch.cat(params).numpy().tobytes()


def load_flat_parameters(module: torch.nn.Module, data: bytes) -> None:
    """Copies :func:`flat_parameters`' buffer into ``module``'s parameters (a module of the same structure)."""
    params = list(module.parameters())
    flat = torch.frombuffer(bytearray(data), dtype=params[0].dtype)
    with torch.no_grad():
        for p, chunk in zip(params, flat.split([p.numel() for p in params]), strict=True):
            p.copy_(chunk.view_as(p))


def _stop(conn, process) -> None:
    try:
        conn.send_bytes(pickle.dumps(("stop", None)))
    except (OSError, ValueError):
        pass
    try:
        process.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:  # say, still importing torch on a loaded machine
        process.kill()
        process.wait()  # reaped, so that the process has stopped when close() returns
    conn.close()
