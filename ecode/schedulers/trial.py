"""The record of one asked evaluation of a design."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any


@dataclass(frozen=True)
class Trial:
    """One evaluation of a design at one rung of a schedule.

    Args:
        trial_id: ``0, 1, 2, ...`` in ask order, unique over the whole search.
        config_id: identity of the design; a design promoted to a later rung
            keeps its ``config_id`` (RandomSearch: equal to ``trial_id``).
        bracket: the bracket ``F`` (RandomSearch: ``0``).
        rung: the rung ``i`` inside the bracket (RandomSearch: ``0``).
        design: the design in the design space's own units (stored as a
            tuple of python floats).
        resource: resource units of this trial (``r_i``); the trial costs
            exactly this many units.

    Examples:
        >>> t = Trial(trial_id=0, config_id=0, bracket=3, rung=0,
        ...           design=(0.5, 1.0), resource=1)
        >>> Trial.from_dict(t.to_dict()) == t
        True
        >>> t.to_dict()["design"]
        [0.5, 1.0]
    """

    trial_id: int
    config_id: int
    bracket: int
    rung: int
    design: tuple[float, ...]
    resource: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "design", tuple(float(x) for x in self.design))

    def to_dict(self) -> dict[str, Any]:
        """Returns a JSON-able dict (the design as a list of floats)."""
        return {
            "trial_id": self.trial_id,
            "config_id": self.config_id,
            "bracket": self.bracket,
            "rung": self.rung,
            "design": list(self.design),
            "resource": self.resource,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Trial:
        """Builds a trial from the output of :meth:`to_dict`.

        Args:
            data: a dict with the keys of :meth:`to_dict`.
        """
        names = [f.name for f in fields(cls)]
        missing = [name for name in names if name not in data]
        if missing:
            raise ValueError(f"trial dict is missing keys {missing}: it needs all of {names}")
        return cls(
            trial_id=int(data["trial_id"]),
            config_id=int(data["config_id"]),
            bracket=int(data["bracket"]),
            rung=int(data["rung"]),
            design=tuple(float(x) for x in data["design"]),
            resource=int(data["resource"]),
        )
