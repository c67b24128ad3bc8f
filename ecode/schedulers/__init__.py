"""Design-search schedulers for ECoDe (pure search logic: stdlib + numpy).

Schedulers share an ask/tell interface (:class:`Scheduler`): ``ask()`` gives
the next :class:`Trial` (a design and its resource units), ``tell(trial,
score)`` records how well it did. :class:`HyperBand` and :class:`ECoDe`
run the brackets of :func:`hyperband_brackets` in opposite orders;
:class:`RandomSearch` is the baseline. :func:`steps_per_unit` converts an
environment-step budget into steps per resource unit.
"""

from .base import Scheduler
from .brackets import hyperband_brackets, total_resource
from .budget import steps_per_unit
from .hyperband import ECoDe, HyperBand
from .random_search import RandomSearch
from .trial import Trial

__all__ = [
    "ECoDe",
    "HyperBand",
    "RandomSearch",
    "Scheduler",
    "Trial",
    "hyperband_brackets",
    "steps_per_unit",
    "total_resource",
]
