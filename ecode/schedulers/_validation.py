"""Small argument checks shared by the scheduler modules (private)."""

from __future__ import annotations

import numbers


def check_int(value: object, name: str, minimum: int) -> int:
    """Returns ``value`` as a python int, or raises a one-line ``ValueError``.

    Booleans are rejected even though ``bool`` subclasses ``int``.
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Integral)
        or value < minimum
    ):
        raise ValueError(
            f"{name}={value!r} is invalid: {name} must be an integer >= {minimum}"
        )
    return int(value)
