"""A TorchRL env over gymnasium MuJoCo envs, one design (one compiled model) per sub-env."""

from __future__ import annotations

import warnings

import gymnasium
import mujoco
import numpy as np
import torch
from gymnasium.utils import seeding
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from ecode.envs._batched import check_num_envs, episode_done_spec, resolve_design_update
from ecode.envs.failure import DesignFailure
from ecode.envs.mujoco.gym_env import make_gym_env
from ecode.envs.mujoco.morph import MorphedDesign, morph_design
from ecode.envs.mujoco.robot import RobotSpec, load_robot

__all__ = ["MujocoDesignEnv"]

_UNSTABLE = {
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "mjWARN_BADQPOS",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "mjWARN_BADQVEL",
    int(mujoco.mjtWarning.mjWARN_BADQACC): "mjWARN_BADQACC",
}
_UNSTABLE_IDS = np.array(sorted(_UNSTABLE))


def _warn_from_mujoco(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)


def _route_mujoco_warnings() -> None:
    # MuJoCo's default handler prints and appends to ./MUJOCO_LOG.TXT; send
    # its warnings to Python's `warnings` instead, unless someone set a handler.
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_warn_from_mujoco)


class MujocoDesignEnv(EnvBase):
    """Gymnasium v5 MuJoCo locomotion, batched in one TorchRL env, one design per sub-env.

    Each sub-env is the gymnasium env class of the robot (e.g. ``HopperEnv``
    of ``Hopper-v5``) simulating the compiled model of its design (see
    :func:`~ecode.envs.mujoco.morph_design`): observations, rewards,
    termination and reset noise are gymnasium's. The robot spawns on the
    floor and the ``healthy_z_range`` is scaled with the design's standing
    height. Sub-envs are stepped in a loop in this process (measured faster
    than ``SerialEnv``/``ParallelEnv``/``SyncVectorEnv`` of ``GymWrapper``:
    ``benchmarks/results/mujoco_batching.md``). Sub-envs with equal designs
    share one compiled model.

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

    def __init__(
        self,
        robot,
        num_envs: int = 1,
        design=None,
        *,
        seed: int | None = None,
        device="cpu",
        max_episode_steps: int | None = None,
        check_physics: bool = True,
        explode_at_step: int | None = None,
        **gym_kwargs,
    ) -> None:
        robot = load_robot(robot)
        num_envs = check_num_envs(num_envs)
        steps = robot.max_episode_steps if max_episode_steps is None else max_episode_steps
        if steps is None:
            steps = gymnasium.spec(robot.env_id).max_episode_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(
                f"max_episode_steps={steps!r} is invalid: must be an integer >= 1"
            )
        if explode_at_step is not None and (
            isinstance(explode_at_step, bool) or not isinstance(explode_at_step, int) or explode_at_step < 1
        ):
            raise ValueError(
                f"explode_at_step={explode_at_step!r} is invalid: must be an integer >= 1 or None"
            )
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        _route_mujoco_warnings()
        self.robot: RobotSpec = robot
        self.design_space = robot.design_space
        self.num_envs = num_envs
        self.max_episode_steps = steps
        self.check_physics = bool(check_physics)
        self.explode_at_step = explode_at_step
        self._gym_kwargs = dict(gym_kwargs)
        self._steps_taken = 0
        self.design_version = 0
        space = self.design_space
        theta = space._check(space.default if design is None else design, torch.float64)
        if theta.ndim == 1:
            theta = theta.expand(num_envs, space.dim)
        if theta.shape != (num_envs, space.dim):
            raise ValueError(
                f"design shape {list(theta.shape)} is invalid: expected [{space.dim}] or "
                f"[{num_envs}, {space.dim}]"
            )
        self._design = theta.numpy().copy()
        cache: dict[tuple[float, ...], MorphedDesign] = {}
        self._morphed = [self._morph(row, cache) for row in self._design]
        self._envs = [self._make_gym_env(m) for m in self._morphed]
        self._obs = np.zeros(
            (num_envs, *self._envs[0].observation_space.shape), dtype=np.float32
        )
        self.step_count = np.zeros(num_envs, dtype=np.int64)
        self._make_specs()
        if seed is not None:
            self.set_seed(seed)

    # ------------------------------------------------------------------ building
    def _morph(self, row: np.ndarray, cache: dict) -> MorphedDesign:
        key = tuple(float(v) for v in row)
        if key not in cache:
            cache[key] = morph_design(self.robot, key)
        return cache[key]

    def _make_gym_env(self, morphed: MorphedDesign):
        try:
            return make_gym_env(morphed, **self._gym_kwargs)
        except (TypeError, ValueError):
            raise
        except Exception as err:
            raise DesignFailure(
                self.robot.name, morphed.as_dict(), f"the gymnasium env could not be built: {err}"
            ) from err

    def _make_specs(self) -> None:
        n, dev = self.batch_size, self.device
        space = self._envs[0].action_space
        low = torch.as_tensor(space.low, dtype=torch.float32).expand(*n, *space.shape)
        high = torch.as_tensor(space.high, dtype=torch.float32).expand(*n, *space.shape)
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*n, *self._obs.shape[1:]), dtype=torch.float32, device=dev),
            shape=n,
        )
        self.action_spec = Bounded(
            low=low.clone(), high=high.clone(), shape=(*n, *space.shape), dtype=torch.float32, device=dev
        )
        self.reward_spec = Unbounded(shape=(*n, 1), dtype=torch.float32, device=dev)
        self.done_spec = episode_done_spec(n, dev)

    # ------------------------------------------------------------------ design
    @property
    def design(self) -> torch.Tensor:
        """Current designs, own units: float32 ``[num_envs, dim]`` (a copy)."""
        return torch.from_numpy(self._design.copy()).float()

    def set_design(self, theta, env_ids=None) -> None:
        """Gives some or all sub-envs a new design (a new compiled model).

        A sub-env whose design changes gets a new gymnasium env built from
        its new model; its physics state (``qpos``, ``qvel``), step count and
        random generator carry over, so the episode goes on with the new body
        from the current pose (reset it to spawn the new body on the floor).
        Sub-envs whose design is unchanged are left alone.

        Args:
            theta (tensor or sequence): own units, shape ``[dim]`` (same design
                everywhere) or ``[len(env_ids), dim]`` / ``[num_envs, dim]``.
            env_ids (sequence of int, LongTensor or bool mask, optional): the
                sub-envs to change; ``None`` means all.

        Raises:
            ValueError: a design of the wrong shape or outside the box.
            DesignFailure: a new design's model does not compile.
        """
        ids, values = resolve_design_update(
            self.design_space, theta, self.batch_size, env_ids, torch.float64, "cpu"
        )
        targets = range(self.num_envs) if ids is None else ids.tolist()
        rows = values.reshape(-1, self.design_space.dim).numpy()
        cache: dict[tuple[float, ...], MorphedDesign] = {}
        changed = False
        for i, row in zip(targets, rows):
            if np.array_equal(row, self._design[i]):
                continue
            morphed = self._morph(row, cache)
            old, new = self._envs[i], self._make_gym_env(morphed)
            new.np_random = old.np_random
            new.set_state(old.data.qpos.copy(), old.data.qvel.copy())
            old.close()
            self._envs[i], self._morphed[i] = new, morphed
            self._design[i] = row
            changed = True
        if changed:
            self.design_version += 1

    def morphed(self, index: int) -> MorphedDesign:
        """The :class:`~ecode.envs.mujoco.MorphedDesign` (model, spawn pose) of sub-env ``index``."""
        return self._morphed[index]

    def gym_env(self, index: int):
        """The gymnasium env of sub-env ``index`` (its ``model``/``data`` are the MuJoCo ones)."""
        return self._envs[index]

    # ------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        for i, env in enumerate(self._envs):
            env.np_random, _ = seeding.np_random(None if seed is None else int(seed) + i)

    # ------------------------------------------------------------------ physics checks
    def _fail(self, i: int, what: str) -> DesignFailure:
        return DesignFailure(
            self.robot.name,
            self._morphed[i].as_dict(),
            f"sub-env {i} at step {int(self.step_count[i])}: {what}",
            sub_env=i,
        )

    def _check(self, ids) -> None:
        bad_obs = ~np.isfinite(self._obs).all(axis=1)
        for i in ids:
            data = self._envs[i].data
            flags = data.warning.number[_UNSTABLE_IDS]
            if flags.any():
                kind = _UNSTABLE[int(_UNSTABLE_IDS[np.flatnonzero(flags)[0]])]
                raise self._fail(
                    i, f"MuJoCo warning {kind} (non-finite or huge state: the simulation is unstable)"
                )
            if bad_obs[i] or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
                raise self._fail(i, "non-finite observation, qpos or qvel")

    # ------------------------------------------------------------------ reset / step
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if reset is None:
            ids = range(self.num_envs)
        else:
            ids = reset.reshape(self.num_envs).nonzero().squeeze(-1).tolist()
        for i in ids:
            self._obs[i], _ = self._envs[i].reset()
            self.step_count[i] = 0
        if self.check_physics:
            self._check(ids)
        zeros = torch.zeros((self.num_envs, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                "observation": torch.from_numpy(self._obs.copy()).to(self.device),
                "done": zeros,
                "terminated": zeros.clone(),
                "truncated": zeros.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().cpu().numpy()
        n = self.num_envs
        reward = np.empty(n, dtype=np.float64)
        terminated = np.empty(n, dtype=bool)
        self._steps_taken += 1
        if self._steps_taken == self.explode_at_step:
            self._envs[0].data.qvel[:] = np.nan
        obs = self._obs
        for i, env in enumerate(self._envs):
            obs[i], reward[i], terminated[i], _, _ = env.step(action[i])
        self.step_count += 1
        if self.check_physics:
            self._check(range(n))
        dev = self.device
        terminated_t = torch.from_numpy(terminated).unsqueeze(-1).to(dev)
        truncated_t = torch.from_numpy(self.step_count >= self.max_episode_steps).unsqueeze(-1).to(dev)
        return TensorDict(
            {
                "observation": torch.from_numpy(obs.copy()).to(dev),
                "reward": torch.from_numpy(reward.astype(np.float32)).unsqueeze(-1).to(dev),
                "done": terminated_t | truncated_t,
                "terminated": terminated_t,
                "truncated": truncated_t,
            },
            batch_size=self.batch_size,
            device=dev,
        )

    def close(self, *, raise_if_closed: bool = True) -> None:
        for env in getattr(self, "_envs", ()):
            env.close()
        super().close(raise_if_closed=raise_if_closed)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(robot={self.robot.name!r}, num_envs={self.num_envs}, "
            f"max_episode_steps={self.max_episode_steps}, device={self.device})"
        )
