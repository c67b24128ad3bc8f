"""Design-parameterised environments for ECoDe.

Natively batched torch envs whose physics depend on a design ``θ``
(:class:`CartPoleEnv`, :class:`AcrobotEnv`), the :class:`DesignSpace` boxes
``θ`` lives in, and the :class:`DesignConditioning` transform that appends the
normalised ``θ`` to every observation. :func:`make_env` builds any registered
env with its conditioning.
"""

from ecode.envs.acrobot import AcrobotEnv
from ecode.envs.cartpole import CartPoleEnv
from ecode.envs.conditioning import DesignConditioning
from ecode.envs.design_space import DesignParameter, DesignSpace
from ecode.envs.registry import env_names, get_design_space, make_env

__all__ = [
    "AcrobotEnv",
    "CartPoleEnv",
    "DesignConditioning",
    "DesignParameter",
    "DesignSpace",
    "env_names",
    "get_design_space",
    "make_env",
]
