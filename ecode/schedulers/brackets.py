"""HyperBand bracket tables, computed with exact integer arithmetic.

A bracket ``F`` is a successive-halving run with ``F + 1`` rungs. Rung ``i``
holds ``n_i`` configurations, each trained for ``r_i`` resource units; after
rung ``i`` the best ``n_{i+1}`` configurations are promoted to rung ``i + 1``.
No floating-point ``log``/``pow`` is used anywhere: ``log_3(243)`` evaluates
to ``4.999...`` in floating point, which would silently drop a bracket.
"""

from __future__ import annotations

from collections.abc import Sequence

from ._validation import check_int

ROUNDINGS = ("li", "paper_table")


def max_bracket(max_resource: int, eta: int) -> int:
    """Returns ``F_max``, the largest ``s`` with ``eta**s <= max_resource``.

    Args:
        max_resource: the resource ``M`` of a trial at the top rung (``>= 1``).
        eta: the reduction factor between rungs (``>= 2``).

    Examples:
        >>> max_bracket(243, 3)
        5
        >>> max_bracket(26, 3)
        2
    """
    max_resource = check_int(max_resource, "max_resource", 1)
    eta = check_int(eta, "eta", 2)
    s = 0
    while eta ** (s + 1) <= max_resource:
        s += 1
    return s


def hyperband_brackets(max_resource: int, eta: int, rounding: str = "li") -> list[list[tuple[int, int]]]:
    """Returns the HyperBand schedule as one list of rungs per bracket.

    The result is indexed by bracket ``F = 0 .. F_max`` (``F_max`` from
    :func:`max_bracket`); bracket ``F`` is ``[(n_0, r_0), ..., (n_F, r_F)]``.
    With ``B = (F_max + 1) * M`` and ``p = M // eta**F``:

    - ``rounding="li"`` (Li et al. 2018, Algorithm 1 of the ECoDe paper):
      ``n = ceil(B / M * eta**F / (F + 1)) = ceil((F_max + 1) * eta**F / (F + 1))``
      and ``n_i = n // eta**i``.
    - ``rounding="paper_table"``: ``n_i = eta**(F - i)``.

    In both, ``r_i = p * eta**i``. The minimum resource ``M * eta**-F`` is
    floored to an integer (``M // eta**F``), so when ``M`` is not a power of
    ``eta`` the top rung ``r_F`` can be smaller than ``M``.

    Args:
        max_resource: ``M``, resource units of a trial at the top rung (int ``>= 1``).
        eta: the reduction factor (int ``>= 2``).
        rounding: ``"li"`` or ``"paper_table"``.

    Examples:
        >>> hyperband_brackets(27, 3)[2]
        [(12, 3), (4, 9), (1, 27)]
        >>> hyperband_brackets(27, 3, rounding="paper_table")[2]
        [(9, 3), (3, 9), (1, 27)]
        >>> hyperband_brackets(1, 3)
        [[(1, 1)]]
    """
    if rounding not in ROUNDINGS:
        raise ValueError(f"rounding={rounding!r} is invalid: rounding must be one of {ROUNDINGS}")
    f_max = max_bracket(max_resource, eta)
    brackets = []
    for f in range(f_max + 1):
        p = max_resource // eta**f
        if rounding == "li":
            n = -(-((f_max + 1) * eta**f) // (f + 1))
            counts = [n // eta**i for i in range(f + 1)]
        else:
            counts = [eta ** (f - i) for i in range(f + 1)]
        brackets.append([(counts[i], p * eta**i) for i in range(f + 1)])
    return brackets


def total_resource(brackets: Sequence[Sequence[tuple[int, int]]]) -> int:
    """Returns the sum of ``n_i * r_i`` over all brackets and rungs.

    Args:
        brackets: a table as returned by :func:`hyperband_brackets`.

    Examples:
        >>> total_resource(hyperband_brackets(27, 3))
        423
    """
    return sum(n * r for rungs in brackets for n, r in rungs)
