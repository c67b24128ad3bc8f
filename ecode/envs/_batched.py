"""Shared plumbing for the natively batched, design-parameterised envs.

Not public API: :class:`~ecode.envs.CartPoleEnv` and
:class:`~ecode.envs.AcrobotEnv` subclass :class:`DesignEnvBase`, which owns the
done/reward specs, the per-sub-env step counter (truncation), partial resets
through ``"_reset"``, partial steps through ``"_step"``, seeding and
``set_design``. A subclass provides the physics.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ecode.envs.design_space import DesignSpace

__all__ = ["DesignEnvBase", "check_num_envs", "episode_done_spec", "reset_output", "resolve_design_update"]


def episode_done_spec(batch_size, device) -> Composite:
    """The ``done`` / ``terminated`` / ``truncated`` spec of a batched episodic env."""
    flag = lambda: Categorical(2, shape=(*batch_size, 1), dtype=torch.bool, device=device)  # noqa: E731
    return Composite(done=flag(), terminated=flag(), truncated=flag(), shape=batch_size)


def reset_output(observation: torch.Tensor, batch_size, device) -> TensorDict:
    """What a batched episodic env's ``_reset`` returns: the observation, all done flags false."""
    zeros = torch.zeros((*batch_size, 1), dtype=torch.bool, device=device)
    return TensorDict(
        {"observation": observation, "done": zeros, "terminated": zeros.clone(), "truncated": zeros.clone()},
        batch_size=batch_size,
        device=device,
    )


def check_num_envs(num_envs) -> int:
    """Returns ``num_envs`` if it is an integer >= 1, else raises ValueError."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs={num_envs!r} is invalid: must be an integer >= 1")
    return num_envs


def _env_ids_tensor(env_ids, n: int, device) -> torch.Tensor:
    """Converts env ids (ints, a LongTensor or a bool mask of length n) to a LongTensor."""
    ids = torch.as_tensor(env_ids, device=device)
    if ids.dtype == torch.bool:
        if ids.shape != (n,):
            raise ValueError(f"env_ids mask of shape {list(ids.shape)} is invalid: expected [{n}]")
        return ids.nonzero().squeeze(-1)
    if ids.is_floating_point() or ids.is_complex():
        raise ValueError(f"env_ids {env_ids!r} is invalid: expected integer indices")
    ids = ids.reshape(-1).long()
    if ids.numel() and (int(ids.min()) < 0 or int(ids.max()) >= n):
        raise ValueError(f"env_ids {ids.tolist()} out of range: must be in [0, {n - 1}]")
    return ids


def resolve_design_update(
    space: DesignSpace,
    theta,
    batch_size: torch.Size,
    env_ids,
    dtype: torch.dtype,
    device,
) -> tuple[torch.Tensor | None, torch.Tensor]:
    """Validates a design update and returns ``(ids, values)``.

    ``theta`` is either one design of shape ``[dim]`` (broadcast to every
    targeted sub-env) or one design per targeted sub-env. With ``env_ids=None``
    every sub-env is targeted and ``values`` has shape ``[*batch_size, dim]``;
    otherwise ``env_ids`` index the first batch dimension and ``values`` has
    shape ``[len(ids), *batch_size[1:], dim]`` (``ids`` is a LongTensor).
    """
    values = space.validate(theta, dtype).to(device)
    if env_ids is None:
        ids = None
        target = torch.Size((*batch_size, space.dim))
    else:
        if not len(batch_size):
            raise ValueError(f"env_ids={env_ids!r} is invalid for an unbatched env: use env_ids=None")
        ids = _env_ids_tensor(env_ids, batch_size[0], device)
        target = torch.Size((ids.numel(), *batch_size[1:], space.dim))
    if values.ndim != 1 and values.shape != target:
        raise ValueError(f"design shape {list(values.shape)} is invalid: expected [{space.dim}] or {list(target)}")
    return ids, values.expand(target)


class DesignEnvBase(EnvBase):
    """Base for batched envs with one design per sub-env.

    Subclasses set the class attributes ``design_space``, ``observation_size``
    and ``num_actions`` and implement :meth:`_initial_state`,
    :meth:`_apply_design`, :meth:`_advance` and :meth:`_observation`.

    The physics state is the public float64 tensor :attr:`state` of shape
    ``[num_envs, state_size]``. It may be overwritten (e.g. by tests, to start
    from a given state): ``env.state[i] = ...``; the next step starts from it.
    :attr:`design_version` is an int bumped by every :meth:`set_design`, so
    wrappers (:class:`~ecode.envs.DesignConditioning`) can notice changes.
    """

    design_space: DesignSpace
    observation_size: int
    num_actions: int
    state_size: int = 4

    def __init__(
        self,
        num_envs: int = 1,
        design=None,
        *,
        max_episode_steps: int = 500,
        device="cpu",
        seed: int | None = None,
    ) -> None:
        num_envs = check_num_envs(num_envs)
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps={max_episode_steps!r} is invalid: must be an integer >= 1")
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        dev = self.device
        # buffers, so that ``env.to(device)`` moves them.
        self.register_buffer("state", torch.zeros(num_envs, self.state_size, dtype=torch.float64, device=dev))
        self.register_buffer("step_count", torch.zeros(num_envs, dtype=torch.int64, device=dev))
        self.register_buffer(
            "_design",
            torch.empty(num_envs, self.design_space.dim, dtype=torch.float64, device=dev),
        )
        self._make_specs()
        self.design_version = 0
        self.set_design(self.design_space.default if design is None else design)
        self.rng: torch.Generator | None = None
        self.set_seed(seed)

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        n, dev = self.batch_size, self.device
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*n, self.observation_size), dtype=torch.float32, device=dev),
            shape=n,
        )
        self.action_spec = Categorical(self.num_actions, shape=n, dtype=torch.int64, device=dev)
        self.reward_spec = Unbounded(shape=(*n, 1), dtype=torch.float32, device=dev)
        self.done_spec = episode_done_spec(n, dev)

    # ------------------------------------------------------------------ design
    @property
    def design(self) -> torch.Tensor:
        """Current designs, own units: float32 ``[num_envs, dim]`` (a copy)."""
        return self._design.float()

    def set_design(self, theta, env_ids=None) -> None:
        """Changes the physical design of some or all sub-envs.

        The change applies from the next step on; it does not reset the
        sub-envs (reset them yourself if an episode must start fresh).

        Args:
            theta (tensor or sequence): own units, shape ``[dim]`` (same design
                everywhere) or ``[len(env_ids), dim]`` / ``[num_envs, dim]``.
            env_ids (sequence of int, LongTensor or bool mask, optional): the
                sub-envs to change; ``None`` means all.
        """
        ids, values = resolve_design_update(
            self.design_space, theta, self.batch_size, env_ids, torch.float64, self.device
        )
        if ids is None:
            self._design.copy_(values)
        else:
            self._design[ids] = values
        self._apply_design(self._design)
        self.design_version += 1

    # ------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        rng = torch.Generator(device=self.device)
        if seed is None:
            rng.seed()
        else:
            rng.manual_seed(int(seed))
        self.rng = rng

    # ------------------------------------------------------------------ snapshots
    def snapshot(self) -> dict:
        """The sub-envs' states, step counts and random generator, for :meth:`restore` (a run checkpointed
        inside a trial resumes from it)."""
        return {
            "design": self._design.clone(),
            "state": self.state.clone(),
            "step_count": self.step_count.clone(),
            "generator": self.rng.get_state(),
        }

    def restore(self, snapshot: dict) -> None:
        """Puts the sub-envs in the state :meth:`snapshot` recorded, so that they step on exactly as then.

        Raises:
            ValueError: the snapshot is of other designs or another number of sub-envs.
        """
        design = snapshot["design"]
        if design.shape != self._design.shape or not torch.equal(design.to(self._design), self._design):
            raise ValueError(
                f"the snapshot is of {design.shape[0]} sub-envs of other designs: "
                f"restore it into an env of the same {self.num_envs} designs"
            )
        self.state.copy_(snapshot["state"])
        self.step_count.copy_(snapshot["step_count"])
        self.rng.set_state(snapshot["generator"])

    # ------------------------------------------------------------------ reset / step
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        fresh = self._initial_state(self.num_envs)
        if reset is None:
            self.state.copy_(fresh)
            self.step_count.zero_()
        else:
            mask = reset.reshape(self.num_envs)
            self.state.copy_(torch.where(mask.unsqueeze(-1), fresh, self.state))
            self.step_count.masked_fill_(mask, 0)
        return reset_output(self._observation(), self.batch_size, self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        partial = tensordict.get("_step", None)
        if partial is not None:
            return self._partial_step(tensordict, action, partial.reshape(self.num_envs))
        terminated, reward = self._advance(action)
        self.step_count += 1
        truncated = self.step_count >= self.max_episode_steps
        terminated = terminated.unsqueeze(-1)
        truncated = truncated.unsqueeze(-1)
        return TensorDict(
            {
                "observation": self._observation(),
                "reward": reward,
                "done": terminated | truncated,
                "terminated": terminated,
                "truncated": truncated,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _partial_step(self, tensordict, action, mask) -> TensorDictBase:
        """Steps only the sub-envs where ``mask`` is True (rare path)."""
        old_state = self.state.clone()
        terminated, reward = self._advance(action)
        m1 = mask.unsqueeze(-1)
        self.state.copy_(torch.where(m1, self.state, old_state))
        self.step_count += mask.long()
        truncated = (self.step_count >= self.max_episode_steps).unsqueeze(-1)
        terminated = terminated.unsqueeze(-1)
        out = {
            "observation": self._observation(),
            "reward": torch.where(m1, reward, torch.zeros_like(reward)),
        }
        for key, value in (
            ("done", terminated | truncated),
            ("terminated", terminated),
            ("truncated", truncated),
        ):
            prev = tensordict.get(key, None)
            prev = torch.zeros_like(value) if prev is None else prev.reshape(value.shape)
            out[key] = torch.where(m1, value, prev)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    # ------------------------------------------------------------------ physics hooks
    def _initial_state(self, n: int) -> torch.Tensor:
        """Returns ``n`` fresh float64 states ``[n, state_size]`` drawn with ``self.rng``."""
        raise NotImplementedError

    def _apply_design(self, design: torch.Tensor) -> None:
        """Recomputes the physical constants from ``design`` (float64 ``[N, dim]``)."""
        raise NotImplementedError

    def _advance(self, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Integrates one step of every sub-env in place on ``self.state``.

        Returns ``(terminated [N] bool, reward [N, 1] float32)``.
        """
        raise NotImplementedError

    def _observation(self) -> torch.Tensor:
        """Returns the float32 observation ``[N, observation_size]`` of ``self.state``."""
        raise NotImplementedError

    def _uniform(self, n: int, low: float, high: float) -> torch.Tensor:
        """``[n, state_size]`` float64 uniform draws in ``[low, high)`` from ``self.rng``."""
        gen = self.rng
        u = torch.rand((n, self.state_size), generator=gen, dtype=torch.float64, device=gen.device)
        return (low + (high - low) * u).to(self.device)

    def to(self, device) -> DesignEnvBase:
        out = super().to(device)
        # derived physical constants are plain attributes: rebuild them.
        self._apply_design(self._design)
        return out

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(num_envs={self.num_envs}, "
            f"max_episode_steps={self.max_episode_steps}, device={self.device})"
        )
