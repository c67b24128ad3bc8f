"""Gymnasium's v5 MuJoCo env classes, run on a design's compiled model.

Gymnasium's envs load their model from ``xml_file``. ``MjSpec.to_xml``
writes 6 significant digits, enough for a design file but not to reproduce a
model: Ant-v5 loaded from its own round-tripped XML drifts ~2e-2 from
gymnasium's in 50 steps. So the env classes are subclassed to take the
compiled :class:`mujoco.MjModel` itself (no temporary files); everything else
(observations, rewards, termination, reset noise) is gymnasium's code.
"""

from __future__ import annotations

import gymnasium
import mujoco
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.envs.registration import load_env_creator

from ecode.envs.mujoco.morph import MorphedDesign

__all__ = ["gym_base_class", "gym_env_class", "make_gym_env"]

_CLASSES: dict[str, type] = {}


class _CompiledModel:
    """Mixin for a gymnasium ``MujocoEnv`` subclass: simulate a given model."""

    def __init__(self, *, model: mujoco.MjModel, **kwargs) -> None:
        self._compiled_model = model
        super().__init__(**kwargs)

    def _initialize_simulation(self):
        model = self._compiled_model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)


def gym_base_class(env_id: str) -> type:
    """Gymnasium's ``MujocoEnv`` class of ``env_id`` (e.g. ``HopperEnv`` for ``"Hopper-v5"``).

    Examples:
        >>> gym_base_class("Hopper-v5").__name__
        'HopperEnv'
    """
    try:
        entry_point = gymnasium.spec(env_id).entry_point
    except gymnasium.error.Error as err:
        raise ValueError(f"env_id {env_id!r} is not a registered gymnasium env: {err}") from None
    base = load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    if not (isinstance(base, type) and issubclass(base, MujocoEnv)):
        raise ValueError(f"env_id {env_id!r} is not a gymnasium MujocoEnv class: {base!r}")
    return base


def gym_env_class(env_id: str) -> type:
    """The gymnasium env class of ``env_id`` (e.g. ``"Hopper-v5"``), taking ``model=``.

    Examples:
        >>> gym_env_class("Hopper-v5").__name__
        'DesignHopperEnv'
    """
    cls = _CLASSES.get(env_id)
    if cls is None:
        base = gym_base_class(env_id)
        cls = type(f"Design{base.__name__}", (_CompiledModel, base), {"__module__": __name__})
        _CLASSES[env_id] = cls
    return cls


def make_gym_env(morphed: MorphedDesign, **kwargs):
    """A gymnasium env (unwrapped: no time limit, no checker) simulating ``morphed``.

    Its ``init_qpos`` is the design's spawn pose on the floor, and the
    robot's ``height_scaled`` kwargs (e.g. ``healthy_z_range``) are scaled by
    the design's height ratio.

    Args:
        morphed (MorphedDesign): the design.
        **kwargs: gymnasium kwargs of the env class (``xml_file`` is not allowed).
    """
    if "xml_file" in kwargs:
        raise ValueError("xml_file is set by the design: remove it from the env kwargs")
    robot = morphed.robot
    env = gym_env_class(robot.env_id)(model=morphed.model, xml_file=robot.base_xml, **morphed.gym_kwargs(kwargs))
    env.init_qpos = morphed.init_qpos.copy()
    return env
