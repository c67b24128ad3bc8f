"""The collector process of :class:`ecode.upn.overlap.CollectorProcess`: ``python -m ecode.upn._collector_worker FD``.

It serves requests on the socket ``FD``: open a trial (build its env and a
:class:`~ecode.upn.FastCollector`), snapshot or restore the collector, collect a batch with given weights and torch
generator state (and, with ``ppo.overlap_refresh``, newer weights read from the
socket at given rollout steps), close the trial, stop. Each reply is ``("ok", value)`` or
``("error", exception)``; the trainer raises the exception (a
:class:`~ecode.envs.DesignFailure` is scored there).
"""

from __future__ import annotations

import collections
import pickle
import signal
import sys
from collections.abc import Sequence
from multiprocessing.connection import Connection

import torch

from ecode.heap import release_free_memory
from ecode.upn.collector import FastCollector, check_fast_collectable
from ecode.upn.overlap import load_flat_parameters


def serve(conn: Connection) -> None:
    """Answers requests on ``conn`` until it is told to stop or the trainer goes away."""
    torch.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C stops the trainer, which stops this process
    env = collector = batches = actor = None
    while True:
        try:
            request = conn.recv_bytes()
        except (EOFError, OSError):  # the trainer's process is gone
            return
        try:
            kind, args = pickle.loads(request)
            if kind == "stop":
                return
            if kind in ("open", "close") and env is not None:
                env.close()
                env = collector = batches = None
                release_free_memory()  # what the closed trial's env left
            value = None
            if kind == "open":
                env_fn, env_kwargs, actor, collect_kwargs = args
                env = env_fn(**env_kwargs)
                check_fast_collectable(env, "ppo.overlap=true", "set ppo.overlap=false")
                collector = FastCollector(env, actor, **collect_kwargs)
                batches = iter(collector)
            elif kind == "snapshot":
                value = collector.snapshot()
            elif kind == "restore":
                collector.restore(args)
                batches = iter(collector)  # from the restored state on
            elif kind == "collect":
                weights, rng, refresh_steps = args
                actor.load_state_dict(weights)
                torch.set_rng_state(rng)
                refresh = Refresh(conn, actor, refresh_steps)
                collector.before_step = refresh if refresh_steps else None
                try:
                    value = (next(batches), torch.get_rng_state())
                finally:
                    refresh.drain()  # after a failure too: the trainer sends every refresh it owes, or an abort
            reply = ("ok", value)
        except Exception as err:
            reply = ("error", err)
        try:
            conn.send_bytes(pickle.dumps(reply))
        except (pickle.PicklingError, TypeError, AttributeError) as err:  # an exception that does not pickle
            conn.send_bytes(pickle.dumps(("error", RuntimeError(f"collector process: {reply[1]!r} ({err})"))))
        except OSError:  # the trainer's process is gone
            return


class Refresh:
    """``ppo.overlap_refresh``: loads the weights the trainer sends as its update goes on, at the rollout steps
    they are due (``steps``, one message each, in order); a ``FastCollector``'s ``before_step``.

    The steps are fixed when the batch is asked for, so which weights act at which step does not depend on
    the two processes' timing; a refresh that has not arrived when it is due is waited for. An ``abort``
    message (the trainer's trial was cut short) ends the waiting: the batch finishes with the weights it has.
    """

    def __init__(self, conn: Connection, actor: torch.nn.Module, steps: Sequence[int]):
        self.conn, self.actor = conn, actor
        self.due = collections.Counter(steps)
        self.left = len(steps)

    def __call__(self, t: int) -> None:
        for _ in range(self.due.pop(t, 0)):
            weights = self._receive()
            if weights is not None:
                load_flat_parameters(self.actor, weights)

    def _receive(self) -> bytes | None:
        if not self.left:
            return None
        kind, weights = pickle.loads(self.conn.recv_bytes())
        if kind != "weights":  # "abort", or "stop" (the trainer closed the worker during a batch)
            self.left = 0
            if kind == "stop":
                raise SystemExit(0)
            return None
        self.left -= 1
        return weights

    def drain(self) -> None:
        """Reads the refreshes not yet read (their steps were never reached), so the next request starts clean."""
        while self.left:
            self._receive()


if __name__ == "__main__":
    serve(Connection(int(sys.argv[1])))
