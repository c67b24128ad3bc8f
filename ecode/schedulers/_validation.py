"""Small argument checks shared by the scheduler modules (private)."""

from __future__ import annotations

import math
import numbers


def check_int(value: object, name: str, minimum: int) -> int:
    """Returns ``value`` as a python int, or raises a one-line ``ValueError``.

    Booleans are rejected even though ``bool`` subclasses ``int``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name}={value!r} is invalid: {name} must be an integer >= {minimum}")
    return int(value)


def check_float(value: object, name: str, low: float, high: float | None = None) -> float:
    """Returns ``value`` as a float in ``(low, high]`` (``(low, inf)`` without ``high``), or raises a one-line
    ``ValueError``."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value <= low or (high is not None and value > high):
        allowed = f"in ({low}, {high}]" if high is not None else f"> {low}"
        raise ValueError(f"{name}={value!r} is invalid: {name} must be a number {allowed}")
    return float(value)
