"""The collector process of :class:`ecode.upn.overlap.CollectorProcess`: ``python -m ecode.upn._collector_worker FD``.

It serves requests on the socket ``FD``: open a trial (build its env and a
:class:`~ecode.upn.FastCollector`), collect a batch with given weights and torch
generator state, close the trial, stop. Each reply is ``("ok", value)`` or
``("error", exception)``; the trainer raises the exception (a
:class:`~ecode.envs.DesignFailure` is scored there).
"""
from __future__ import annotations

import pickle
import signal
import sys
from multiprocessing.connection import Connection

import torch

from ecode.upn.collector import FastCollector, check_fast_collectable


def serve(conn: Connection) -> None:
    """Answers requests on ``conn`` until it is told to stop or the trainer goes away."""
    torch.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C stops the trainer, which stops this process
    env = batches = actor = None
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
                env = batches = None
            value = None
            if kind == "open":
                env_fn, env_kwargs, actor, collect_kwargs = args
                env = env_fn(**env_kwargs)
                check_fast_collectable(env, "ppo.overlap=true", "set ppo.overlap=false")
                batches = iter(FastCollector(env, actor, **collect_kwargs))
            elif kind == "collect":
                weights, rng = args
                actor.load_state_dict(weights)
                torch.set_rng_state(rng)
                value = (next(batches), torch.get_rng_state())
            reply = ("ok", value)
        except Exception as err:
            reply = ("error", err)
        try:
            conn.send_bytes(pickle.dumps(reply))
        except (pickle.PicklingError, TypeError, AttributeError) as err:  # an exception that does not pickle
            conn.send_bytes(pickle.dumps(("error", RuntimeError(f"collector process: {reply[1]!r} ({err})"))))


if __name__ == "__main__":
    serve(Connection(int(sys.argv[1])))
