"""What the MuJoCo design envs share, whatever steps their physics.

Not public API: :class:`~ecode.envs.MujocoDesignEnv` (gymnasium's env
classes, one per sub-env) and :class:`~ecode.envs.mujoco.BatchedMujocoEnv`
(one ``MjData`` per sub-env, observations and rewards vectorised) subclass
:class:`MujocoEnvBase`, which owns the constructor arguments, the designs
(one compiled model per distinct design), ``set_design``, the specs, seeding,
partial resets, truncation, the physics checks that raise
:class:`~ecode.envs.DesignFailure` and the ``explode_at_step`` test hook. A
subclass provides the simulation through a few hooks (``_build``,
``_replace_design``, ``_set_generators``, ``_generators``, ``_reset_ids``,
``_advance``, ``mj_model``, ``mj_data``).
"""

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

from ecode.envs._batched import check_num_envs, episode_done_spec, reset_output, resolve_design_update
from ecode.envs.failure import DesignFailure
from ecode.envs.mujoco.morph import MorphedDesign, morph_design
from ecode.envs.mujoco.robot import RobotSpec, load_robot

__all__ = ["UNSTABLE_WARNINGS", "MujocoEnvBase", "route_mujoco_warnings"]

#: MuJoCo warnings that mean the simulation blew up: {mjtWarning id: name}.
UNSTABLE_WARNINGS = {
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "mjWARN_BADQPOS",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "mjWARN_BADQVEL",
    int(mujoco.mjtWarning.mjWARN_BADQACC): "mjWARN_BADQACC",
}
_UNSTABLE_IDS = np.array(sorted(UNSTABLE_WARNINGS))


def data_fields(model: mujoco.MjModel) -> tuple[str, ...]:
    """The names of ``MjData``'s fixed-size arrays for ``model``: the state and everything a step derives from it
    outside the per-step arena (constraints and contacts, which the next step recomputes before it reads them).

    A snapshot copies all of them, not only MuJoCo's integration state, because the envs read derived fields
    between steps: gymnasium's Ant and Humanoid take their position before a step from ``xpos`` and ``xipos``
    as the last step left them.
    """
    fresh = mujoco.MjData(model)  # the arena is empty before the first step, so only fixed-size arrays have size
    return tuple(
        name
        for name in dir(fresh)
        if not name.startswith("_") and isinstance(getattr(fresh, name), np.ndarray) and getattr(fresh, name).size
    )


def copy_data(data: mujoco.MjData, fields: tuple[str, ...]) -> dict[str, torch.Tensor]:
    """Copies of ``data``'s ``fields`` (see :func:`data_fields`), its time and its warning counters, as
    tensors (what a checkpoint holds)."""
    state = {name: torch.from_numpy(getattr(data, name).copy()) for name in fields}
    state["time"] = torch.tensor(data.time, dtype=torch.float64)
    state["warning_number"] = torch.from_numpy(data.warning.number.copy())
    return state


def write_data(data: mujoco.MjData, state: dict[str, torch.Tensor]) -> None:
    """Writes what :func:`copy_data` copied back into ``data`` (of a model of the same layout)."""
    for name, value in state.items():
        if name == "time":
            data.time = float(value)
        elif name == "warning_number":
            data.warning.number[:] = value.numpy()
        else:
            getattr(data, name)[...] = value.numpy()


def _warn_from_mujoco(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)


def route_mujoco_warnings() -> None:
    """Sends MuJoCo's warnings to Python's :mod:`warnings` (``RuntimeWarning``).

    MuJoCo's default handler prints and appends to ``./MUJOCO_LOG.TXT``; a
    handler someone else set is left alone.
    """
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_warn_from_mujoco)


def _check_positive_int(name: str, value, allow_none: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        extra = " or None" if allow_none else ""
        raise ValueError(f"{name}={value!r} is invalid: must be an integer >= 1{extra}")
    return value


class MujocoEnvBase(EnvBase):
    """Base of the MuJoCo design envs: a robot, one design per sub-env.

    See :class:`~ecode.envs.MujocoDesignEnv` for the arguments, keys and
    failure rules, which every backend shares. Subclass hooks:

    * ``_build()``: create the simulations of ``self._morphed`` and
      ``self._obs`` (float32 ``[N, obs_dim]``, the last observations);
    * ``_replace_design(i, morphed)``: give sub-env ``i`` a new model, carrying
      ``qpos``, ``qvel`` and its random generator over;
    * ``_set_generators(gens)``: one ``numpy.random.Generator`` per sub-env;
    * ``_reset_ids(ids)``: reset sub-envs ``ids`` (reset noise), writing their
      observations into ``self._obs[ids]``;
    * ``_advance(action)``: step every sub-env with ``action`` (float32
      ``[N, act_dim]``), update ``self._obs``; return ``(reward float64 [N],
      terminated bool [N])``;
    * ``mj_model(i)`` / ``mj_data(i)``: the ``MjModel`` / ``MjData`` of sub-env ``i``.
    """

    #: the value of ``make_env(..., backend=...)`` that selects the class
    backend: str = ""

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
        _check_positive_int("max_episode_steps", steps)
        _check_positive_int("explode_at_step", explode_at_step, allow_none=True)
        if "xml_file" in gym_kwargs:
            raise ValueError("xml_file is set by the design: remove it from the env kwargs")
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        route_mujoco_warnings()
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
        theta = space.validate(space.default if design is None else design, torch.float64)
        if theta.ndim == 1:
            theta = theta.expand(num_envs, space.dim)
        if theta.shape != (num_envs, space.dim):
            raise ValueError(
                f"design shape {list(theta.shape)} is invalid: expected [{space.dim}] or [{num_envs}, {space.dim}]"
            )
        self._design = theta.numpy().copy()
        cache: dict[tuple[float, ...], MorphedDesign] = {}
        self._morphed = [self._morph(row, cache) for row in self._design]
        self.step_count = np.zeros(num_envs, dtype=np.int64)
        self._build()
        self._make_specs()
        if seed is not None:
            self.set_seed(seed)

    # ------------------------------------------------------------------ building
    def _morph(self, row: np.ndarray, cache: dict) -> MorphedDesign:
        key = tuple(float(v) for v in row)
        if key not in cache:
            cache[key] = morph_design(self.robot, key)
        return cache[key]

    def _make_specs(self) -> None:
        n, dev = self.batch_size, self.device
        # gymnasium's MujocoEnv action space: the actuators' ctrlrange as float32
        bounds = torch.as_tensor(self.mj_model(0).actuator_ctrlrange.astype(np.float32))
        shape = (*n, bounds.shape[0])
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*n, *self._obs.shape[1:]), dtype=torch.float32, device=dev),
            shape=n,
        )
        self.action_spec = Bounded(
            low=bounds[:, 0].expand(shape).clone(),
            high=bounds[:, 1].expand(shape).clone(),
            shape=shape,
            dtype=torch.float32,
            device=dev,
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

        A sub-env whose design changes gets a simulation of its new model;
        its physics state (``qpos``, ``qvel``), step count and random
        generator carry over, so the episode goes on with the new body from
        the current pose (reset it to spawn the new body on the floor).
        Sub-envs whose design is unchanged are left alone; sub-envs given the
        same design share its compiled model.

        Args:
            theta (tensor or sequence): own units, shape ``[dim]`` (same design
                everywhere) or ``[len(env_ids), dim]`` / ``[num_envs, dim]``.
            env_ids (sequence of int, LongTensor or bool mask, optional): the
                sub-envs to change; ``None`` means all.

        Raises:
            ValueError: a design of the wrong shape or outside the box.
            DesignFailure: a new design's model does not compile.
        """
        ids, values = resolve_design_update(self.design_space, theta, self.batch_size, env_ids, torch.float64, "cpu")
        targets = range(self.num_envs) if ids is None else ids.tolist()
        rows = values.reshape(-1, self.design_space.dim).numpy()
        cache = {m.design: m for m in self._morphed}
        changed = False
        for i, row in zip(targets, rows):
            if np.array_equal(row, self._design[i]):
                continue
            morphed = self._morph(row, cache)
            self._replace_design(i, morphed)
            self._morphed[i] = morphed
            self._design[i] = row
            changed = True
        if changed:
            self.design_version += 1

    def morphed(self, index: int) -> MorphedDesign:
        """The :class:`~ecode.envs.mujoco.MorphedDesign` (model, spawn pose) of sub-env ``index``."""
        return self._morphed[index]

    # ------------------------------------------------------------------ state
    def set_physics_state(self, qpos, qvel, env_ids=None) -> None:
        """Sets ``qpos``/``qvel`` of some sub-envs, as gymnasium's ``MujocoEnv.set_state``.

        Writes the state and runs ``mj_forward``; the step count and the last
        observation are left alone (the next step starts from this state).

        Args:
            qpos (array): ``[nq]`` or ``[len(env_ids), nq]``.
            qvel (array): ``[nv]`` or ``[len(env_ids), nv]``.
            env_ids (sequence of int, optional): the sub-envs; ``None`` means all.
        """
        ids = range(self.num_envs) if env_ids is None else [int(i) for i in env_ids]
        nq, nv = self.mj_model(0).nq, self.mj_model(0).nv
        qpos = np.broadcast_to(np.asarray(qpos, dtype=np.float64), (len(ids), nq))
        qvel = np.broadcast_to(np.asarray(qvel, dtype=np.float64), (len(ids), nv))
        for k, i in enumerate(ids):
            data = self.mj_data(i)
            data.qpos[:] = qpos[k]
            data.qvel[:] = qvel[k]
            mujoco.mj_forward(self.mj_model(i), data)
        self._state_changed(list(ids))

    def _state_changed(self, ids) -> None:
        """Called after the physics state of sub-envs ``ids`` was set from outside."""

    # ------------------------------------------------------------------ snapshots
    def snapshot(self) -> dict:
        """Everything the sub-envs will step from: each ``MjData`` (see :func:`data_fields`), the last
        observations, the step counts and the random generators' states.

        :meth:`restore` writes it into an env of the same designs, which then steps on exactly as this
        one would have (a run checkpointed inside a trial resumes from it).
        """
        fields = data_fields(self.mj_model(0))
        return {
            "design": torch.from_numpy(self._design.copy()),
            "observation": torch.from_numpy(self._obs.copy()),
            "step_count": torch.from_numpy(self.step_count.copy()),
            "steps_taken": self._steps_taken,
            "generators": [generator.bit_generator.state for generator in self._generators()],
            "data": [copy_data(self.mj_data(i), fields) for i in range(self.num_envs)],
        }

    def restore(self, snapshot: dict) -> None:
        """Puts the sub-envs in the state :meth:`snapshot` recorded.

        Raises:
            ValueError: the snapshot is of other designs or another number of sub-envs.
        """
        design = snapshot["design"].numpy()
        if design.shape != self._design.shape or not np.array_equal(design, self._design):
            raise ValueError(
                f"the snapshot is of {design.shape[0]} sub-envs of other designs: "
                f"restore it into an env of the same {self.num_envs} designs"
            )
        for i, state in enumerate(snapshot["data"]):
            write_data(self.mj_data(i), state)
        self._obs[:] = snapshot["observation"].numpy()
        self.step_count[:] = snapshot["step_count"].numpy()
        self._steps_taken = int(snapshot["steps_taken"])
        for generator, state in zip(self._generators(), snapshot["generators"], strict=True):
            generator.bit_generator.state = state
        self._state_changed(list(range(self.num_envs)))

    # ------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        # sub-env i is seeded with seed + i, as gymnasium's vector envs do
        self._set_generators(
            [seeding.np_random(None if seed is None else int(seed) + i)[0] for i in range(self.num_envs)]
        )

    # ------------------------------------------------------------------ physics checks
    def _fail(self, i: int, what: str) -> DesignFailure:
        return DesignFailure(
            self.robot.name,
            self._morphed[i].as_dict(),
            f"sub-env {i} at step {int(self.step_count[i])}: {what}",
            sub_env=i,
        )

    def _unstable_flags(self, ids) -> np.ndarray:
        """bool ``[len(ids), len(UNSTABLE_WARNINGS)]``: which instability warnings each sub-env raised."""
        return np.stack([self.mj_data(i).warning.number[_UNSTABLE_IDS] > 0 for i in ids])

    def _state_finite(self, ids) -> np.ndarray:
        """bool ``[len(ids)]``: whether ``qpos`` and ``qvel`` of each sub-env are finite."""
        return np.array(
            [np.isfinite(self.mj_data(i).qpos).all() and np.isfinite(self.mj_data(i).qvel).all() for i in ids],
            dtype=bool,
        )

    def _check(self, ids) -> None:
        """Raises :class:`DesignFailure` for the first sub-env of ``ids`` that blew up."""
        ids = np.asarray(ids, dtype=np.int64)
        if not ids.size:
            return
        flags = self._unstable_flags(ids)
        bad = flags.any(axis=1) | ~np.isfinite(self._obs[ids]).all(axis=1) | ~self._state_finite(ids)
        if not bad.any():
            return
        k = int(np.argmax(bad))
        i = int(ids[k])
        if flags[k].any():
            kind = UNSTABLE_WARNINGS[int(_UNSTABLE_IDS[np.flatnonzero(flags[k])[0]])]
            raise self._fail(i, f"MuJoCo warning {kind} (non-finite or huge state: the simulation is unstable)")
        raise self._fail(i, "non-finite observation, qpos or qvel")

    # ------------------------------------------------------------------ reset / step
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if reset is None:
            ids = np.arange(self.num_envs)
        else:
            ids = np.flatnonzero(reset.reshape(self.num_envs).cpu().numpy())
        if ids.size:
            self._reset_ids(ids)
            self.step_count[ids] = 0
            if self.check_physics:
                self._check(ids)
        return reset_output(torch.from_numpy(self._obs.copy()).to(self.device), self.batch_size, self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().cpu().numpy()
        self._steps_taken += 1
        if self._steps_taken == self.explode_at_step:
            self.mj_data(0).qvel[:] = np.nan
        reward, terminated = self._advance(action)
        self.step_count += 1
        if self.check_physics:
            self._check(np.arange(self.num_envs))
        dev = self.device
        terminated_t = torch.from_numpy(terminated).unsqueeze(-1).to(dev)
        truncated_t = torch.from_numpy(self.step_count >= self.max_episode_steps).unsqueeze(-1).to(dev)
        return TensorDict(
            {
                "observation": torch.from_numpy(self._obs.copy()).to(dev),
                "reward": torch.from_numpy(reward.astype(np.float32)).unsqueeze(-1).to(dev),
                "done": terminated_t | truncated_t,
                "terminated": terminated_t,
                "truncated": truncated_t,
            },
            batch_size=self.batch_size,
            device=dev,
        )

    # ------------------------------------------------------------------ hooks
    def _build(self) -> None:
        raise NotImplementedError

    def _replace_design(self, i: int, morphed: MorphedDesign) -> None:
        raise NotImplementedError

    def _set_generators(self, generators: list) -> None:
        raise NotImplementedError

    def _generators(self) -> list:
        """The sub-envs' numpy generators, in order."""
        raise NotImplementedError

    def _reset_ids(self, ids: np.ndarray) -> None:
        raise NotImplementedError

    def _advance(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def mj_model(self, index: int) -> mujoco.MjModel:
        """The compiled ``MjModel`` sub-env ``index`` simulates."""
        raise NotImplementedError

    def mj_data(self, index: int) -> mujoco.MjData:
        """The ``MjData`` of sub-env ``index`` (write its state with :meth:`set_physics_state`)."""
        raise NotImplementedError

    def control_dt(self, index: int = 0) -> float:
        """Simulated seconds per env step of sub-env ``index``: the physics timestep times the frame skip."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(robot={self.robot.name!r}, num_envs={self.num_envs}, "
            f"max_episode_steps={self.max_episode_steps}, device={self.device})"
        )
