"""HyperBand and ECoDe: the same brackets, visited in opposite orders."""

from __future__ import annotations

from typing import Any

from .base import Scheduler
from .brackets import hyperband_brackets


class HyperBand(Scheduler):
    """HyperBand: brackets ``F = F_max, ..., 0`` (most exploratory first).

    Each bracket is successive halving over the rungs of
    :func:`~ecode.schedulers.brackets.hyperband_brackets`: ``n_0`` fresh
    designs at ``r_0``, then the top ``n_{i+1}`` of rung ``i`` at ``r_{i+1}``.

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        max_resource: ``M``, resource units at the top rung (int ``>= 1``).
        eta: reduction factor between rungs (int ``>= 2``).
        rounding: ``"li"`` or ``"paper_table"`` (see ``hyperband_brackets``).
        seed: seed of the design sampler.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> hb = HyperBand(space, max_resource=27, eta=3)
        >>> [b for b, _ in hb.schedule], hb.total_resource
        ([3, 2, 1, 0], 423)
        >>> t = hb.ask(); (t.bracket, t.rung, t.resource)
        (3, 0, 1)
    """

    def __init__(
        self,
        space: Any,
        max_resource: int = 27,
        eta: int = 3,
        rounding: str = "li",
        seed: int = 0,
    ) -> None:
        table = hyperband_brackets(max_resource, eta, rounding)
        self.max_resource = int(max_resource)
        self.eta = int(eta)
        self.rounding = rounding
        order = self._bracket_order(len(table) - 1)
        super().__init__(space, [(f, table[f]) for f in order], seed=seed)

    @staticmethod
    def _bracket_order(f_max: int) -> list[int]:
        return list(range(f_max, -1, -1))


class ECoDe(HyperBand):
    """ECoDe: HyperBand with brackets visited ``F = 0, ..., F_max``.

    The least exploratory bracket (a few designs trained fully) comes first,
    so the policy is trained on long runs before cheap, many-design brackets.

    Args:
        space: duck-typed design space (``.names``, ``.low``, ``.high``).
        max_resource: ``M``, resource units at the top rung (int ``>= 1``).
        eta: reduction factor between rungs (int ``>= 2``).
        rounding: ``"li"`` or ``"paper_table"``.
        seed: seed of the design sampler.

    Examples:
        >>> from types import SimpleNamespace
        >>> space = SimpleNamespace(names=("x",), low=(0.0,), high=(1.0,))
        >>> ec = ECoDe(space, max_resource=27, eta=3)
        >>> [b for b, _ in ec.schedule]
        [0, 1, 2, 3]
        >>> t = ec.ask(); (t.bracket, t.rung, t.resource)
        (0, 0, 27)
    """

    @staticmethod
    def _bracket_order(f_max: int) -> list[int]:
        return list(range(f_max + 1))
