"""The cores this process may use, and ``env.nthread`` as a thread count.

A module of its own because the config checks a value the MuJoCo backend uses, and the config should not
import an env backend to do so.
"""

from __future__ import annotations

import os

__all__ = ["available_cores", "resolve_nthread"]


def available_cores() -> int:
    """The cores this process may run on: its CPU affinity where the OS has one (Linux), else the CPU count."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def resolve_nthread(nthread: int | str) -> int:
    """``nthread`` as a thread count: ``"auto"`` is :func:`available_cores`.

    Examples:
        >>> resolve_nthread(3), resolve_nthread("auto") == available_cores()
        (3, True)
        >>> resolve_nthread(0)
        Traceback (most recent call last):
        ...
        ValueError: nthread=0 is invalid: must be an integer >= 1 or 'auto' (the cores this process may use)
    """
    if nthread == "auto":
        return available_cores()
    if isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1:
        raise ValueError(
            f"nthread={nthread!r} is invalid: must be an integer >= 1 or 'auto' (the cores this process may use)"
        )
    return nthread
