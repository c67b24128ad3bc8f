"""A TorchRL env over gymnasium MuJoCo envs, one design (one compiled model) per sub-env."""

from __future__ import annotations

import mujoco
import numpy as np

from ecode.envs.failure import DesignFailure
from ecode.envs.mujoco.base import MujocoEnvBase
from ecode.envs.mujoco.gym_env import make_gym_env
from ecode.envs.mujoco.morph import MorphedDesign

__all__ = ["MujocoDesignEnv"]


class MujocoDesignEnv(MujocoEnvBase):
    """Gymnasium v5 MuJoCo locomotion, batched in one TorchRL env, one design per sub-env.

    Each sub-env is the gymnasium env class of the robot (e.g. ``HopperEnv``
    of ``Hopper-v5``) simulating the compiled model of its design (see
    :func:`~ecode.envs.mujoco.morph_design`): observations, rewards,
    termination and reset noise are gymnasium's. The robot spawns on the
    floor and the ``healthy_z_range`` is scaled with the design's standing
    height. Sub-envs are stepped in a loop in this process (faster than
    ``SerialEnv``/``ParallelEnv``/``SyncVectorEnv`` of ``GymWrapper``, which add
    a process or a wrapper per sub-env). Sub-envs with equal designs
    share one compiled model. This is the reference backend
    (``make_env(name, backend="gymnasium")``);
    :class:`~ecode.envs.mujoco.BatchedMujocoEnv` (``backend="batched"``)
    computes the same env natively in batch, faster. Both share
    :class:`~ecode.envs.mujoco.base.MujocoEnvBase` (designs, specs, seeding,
    resets, checks), :meth:`mj_model` / :meth:`mj_data` and
    :meth:`set_physics_state`.

    Keys: ``"observation"`` float32 ``[N, obs_dim]`` (gymnasium's float64
    observation cast, as ``DoubleToFloat`` would); ``"action"`` float32
    ``[N, act_dim]``, ``Bounded`` by the actuators' ``ctrlrange``;
    ``"reward"`` float32 ``[N, 1]``; ``"done"``, ``"terminated"``,
    ``"truncated"`` bool ``[N, 1]``. A sub-env is truncated after
    ``max_episode_steps`` steps (gymnasium's ``TimeLimit`` rule); ``"_reset"``
    resets only the masked sub-envs. Stepping a done sub-env is allowed.

    Physics failures raise :class:`~ecode.envs.DesignFailure`: a design whose
    model does not compile (at construction or :meth:`set_design`), and, when
    ``check_physics`` is on, a non-finite observation, ``qpos`` or ``qvel``
    or a MuJoCo instability warning (``mjWARN_BADQPOS``, ``mjWARN_BADQVEL``,
    ``mjWARN_BADQACC``) after a step or reset. Building the env routes
    MuJoCo's warnings to Python's :mod:`warnings` (``RuntimeWarning``) unless
    a MuJoCo warning handler is already set.

    Args:
        robot (RobotSpec or str): the robot (a bundled name such as
            ``"hopper"``, a robot YAML path, or a :class:`RobotSpec`).
        num_envs (int): number of sub-envs; the batch size is ``[num_envs]``.
        design (tensor or sequence, optional): own units, ``[dim]`` (every
            sub-env) or ``[num_envs, dim]`` (one per sub-env). Defaults to the
            robot's default design.

    Keyword Args:
        seed (int, optional): sub-env ``i`` is seeded with ``seed + i``
            (as gymnasium's vector envs do).
        device (torch.device or str): device of the outputs.
        max_episode_steps (int, optional): truncation horizon; defaults to the
            robot's (1000 for the bundled robots).
        check_physics (bool): check every step for instabilities. Defaults to ``True``.
        explode_at_step (int, optional): test hook: the ``explode_at_step``-th
            call of :meth:`step` (counting from 1 since construction) first
            writes NaN into sub-env 0's ``qvel``, which MuJoCo reports as
            unstable, so that step raises :class:`~ecode.envs.DesignFailure`.
        **gym_kwargs: kwargs of the gymnasium env class (e.g.
            ``ctrl_cost_weight=...``); ``healthy_z_range`` here is the
            default design's and is scaled too; ``xml_file`` is not allowed.

    Attributes:
        robot (RobotSpec): the robot.
        design_space (DesignSpace): its design space.
        max_episode_steps (int): the truncation horizon.
        step_count (numpy.ndarray): int64 ``[N]`` steps since each sub-env's reset.
        design_version (int): bumped by every :meth:`set_design` that changes a design.

    Examples:
        >>> env = MujocoDesignEnv("hopper", num_envs=2, design=[[1.0, 1.0], [0.5, 2.0]], seed=0)
        >>> td = env.rollout(3)
        >>> td["next", "observation"].shape, td["next", "observation"].dtype
        (torch.Size([2, 3, 11]), torch.float32)
        >>> env.max_episode_steps, env.gym_env(1).model.nu
        (1000, 3)
    """

    backend = "gymnasium"

    # ------------------------------------------------------------------ building
    def _build(self) -> None:
        self._envs = [self._make_gym_env(m) for m in self._morphed]
        self._obs = np.zeros((self.num_envs, *self._envs[0].observation_space.shape), dtype=np.float32)

    def _make_gym_env(self, morphed: MorphedDesign):
        try:
            return make_gym_env(morphed, **self._gym_kwargs)
        except (TypeError, ValueError):
            raise
        except Exception as err:
            raise DesignFailure(
                self.robot.name, morphed.as_dict(), f"the gymnasium env could not be built: {err}"
            ) from err

    def _replace_design(self, i: int, morphed: MorphedDesign) -> None:
        old, new = self._envs[i], self._make_gym_env(morphed)
        new.np_random = old.np_random
        new.set_state(old.data.qpos.copy(), old.data.qvel.copy())
        old.close()
        self._envs[i] = new

    def gym_env(self, index: int):
        """The gymnasium env of sub-env ``index`` (its ``model``/``data`` are the MuJoCo ones)."""
        return self._envs[index]

    def mj_model(self, index: int) -> mujoco.MjModel:
        return self._envs[index].model

    def control_dt(self, index: int = 0) -> float:
        return float(self._envs[index].dt)

    def mj_data(self, index: int) -> mujoco.MjData:
        return self._envs[index].data

    # ------------------------------------------------------------------ seeding
    def _set_generators(self, generators: list) -> None:
        for env, gen in zip(self._envs, generators):
            env.np_random = gen

    def _generators(self) -> list:
        return [env.np_random for env in self._envs]

    # ------------------------------------------------------------------ reset / step
    def _reset_ids(self, ids: np.ndarray) -> None:
        for i in ids.tolist():
            self._obs[i], _ = self._envs[i].reset()

    def _advance(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.num_envs
        reward = np.empty(n, dtype=np.float64)
        terminated = np.empty(n, dtype=bool)
        obs = self._obs
        for i, env in enumerate(self._envs):
            obs[i], reward[i], terminated[i], _, _ = env.step(action[i])
        return reward, terminated

    def close(self, *, raise_if_closed: bool = True) -> None:
        for env in getattr(self, "_envs", ()):
            env.close()
        super().close(raise_if_closed=raise_if_closed)
