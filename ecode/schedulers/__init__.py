"""Design-search schedulers for ECoDe (pure search logic: stdlib + numpy).

Schedulers share an ask/tell interface (:class:`Scheduler`): ``ask()`` gives
the next :class:`Trial` (a design and its resource units), ``tell(trial,
score)`` records how well it did. :class:`HyperBand` and :class:`ECoDe`
run the brackets of :func:`hyperband_brackets` in opposite orders;
:class:`RandomSearch` is the baseline. The co-design baselines learn where to
look: :class:`NLimb` (a pruned Gaussian mixture) and :class:`Transform2ActDesign`
(a PPO design stage) draw rounds of designs from a distribution trained on their
scores; :class:`Coadaptation` picks designs by the critic's value estimate,
which the runner binds as ``value_fn``. :func:`steps_per_unit` converts an
environment-step budget into steps per resource unit.
"""

from .base import Scheduler
from .brackets import hyperband_brackets, total_resource
from .budget import steps_per_unit
from .coadaptation import Coadaptation, particle_swarm
from .design_distribution import DesignDistributionSearch, NLimb, Transform2ActDesign
from .hyperband import ECoDe, HyperBand
from .random_search import RandomSearch
from .trial import Trial

__all__ = [
    "Coadaptation",
    "DesignDistributionSearch",
    "ECoDe",
    "HyperBand",
    "NLimb",
    "RandomSearch",
    "Scheduler",
    "Transform2ActDesign",
    "Trial",
    "hyperband_brackets",
    "particle_swarm",
    "steps_per_unit",
    "total_resource",
]
