"""A transform that shows the policy the design it is acting with."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Bounded, Composite
from torchrl.envs.transforms import Transform

from ecode.envs._batched import resolve_design_update
from ecode.envs.design_space import DesignSpace

__all__ = ["DesignConditioning"]


def _settable_base(base) -> bool:
    # Look the method up on the class: batched envs (SerialEnv, ParallelEnv)
    # dispatch unknown attributes to every worker with the same arguments,
    # which would be wrong for per-sub-env designs.
    return callable(getattr(type(base), "set_design", None))


class DesignConditioning(Transform):
    """Writes the current design, normalised to ``[-1, 1]``, into every observation.

    At reset and at every step the design ``θ`` of each sub-env is mapped
    with :meth:`DesignSpace.normalize` and written under ``out_key``; the
    entry is declared in the observation spec as ``Bounded(-1, 1)`` of shape
    ``[*batch, dim]``, float32. A universal policy reads
    ``[observation, design]``.

    The transform holds one design per sub-env (its batch shape follows the
    env's batch size; a single design ``[dim]`` is broadcast to all sub-envs
    the first time the env is used). :meth:`set_design` changes it and, if
    the wrapped base env has a ``set_design(theta, env_ids)`` method (as
    :class:`~ecode.envs.CartPoleEnv` and :class:`~ecode.envs.AcrobotEnv`
    do), forwards the change so the physics follows. On first use, a
    ``design`` given to the constructor is pushed to such a base env; with
    ``design=None`` the base env's own ``design`` is adopted instead (or the
    space's default if the base env has none). A base env that exposes a
    ``design_version`` counter (bumped by its ``set_design``) is watched, so
    a design set on the base env directly, e.g. through ``env.set_design``
    on the ``TransformedEnv``, also reaches the observations.

    Batched torchrl containers (``SerialEnv``/``ParallelEnv``) are never sent
    ``set_design``: to condition the physics of their workers, put a
    ``DesignConditioning`` inside each worker (e.g. build workers with
    :func:`~ecode.envs.make_env`).

    Args:
        space (DesignSpace): the design space (bounds used for normalisation
            and validation).
        design (tensor or sequence, optional): initial design(s), own units,
            shape ``[dim]`` or ``[*batch, dim]``. Defaults to ``space.default``.
        out_key (NestedKey): where to write the normalised design.
            Defaults to ``"design"``.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from ecode.envs import CartPoleEnv
        >>> env = TransformedEnv(
        ...     CartPoleEnv(num_envs=2, seed=0),
        ...     DesignConditioning(CartPoleEnv.design_space, design=[3.0]),
        ... )
        >>> env.reset()["design"]
        tensor([[1.],
                [1.]])
        >>> env.transform.set_design([0.1], env_ids=[1])
        >>> env.rollout(3)["next", "design"][:, -1]
        tensor([[ 1.],
                [-1.]])
        >>> env.base_env.design[:, 0].tolist()
        [3.0, 0.10000000149011612]
    """

    def __init__(
        self,
        space: DesignSpace,
        design=None,
        out_key: NestedKey = "design",
    ) -> None:
        if not isinstance(space, DesignSpace):
            raise ValueError(f"space {space!r} is invalid: expected an ecode.envs.DesignSpace")
        super().__init__(in_keys=[], out_keys=[out_key])
        self.space = space
        self._explicit = design is not None
        theta = space.validate(space.default if design is None else design, torch.float64)
        self.register_buffer("_design", theta.clone())
        self.register_buffer("_design_norm", self._normalized(theta))
        self._synced = False
        self._track = False
        self._seen_version = None

    # ------------------------------------------------------------------ helpers
    @property
    def out_key(self) -> NestedKey:
        """Key of the normalised design entry."""
        return self.out_keys[0]

    def _normalized(self, theta: torch.Tensor) -> torch.Tensor:
        # validated designs are inside the box; clamp float rounding at the ends.
        return self.space.normalize(theta).clamp_(-1.0, 1.0).to(theta.device)

    def _set_buffers(self, theta: torch.Tensor) -> None:
        # New tensors (no in-place update): data already emitted keeps its value.
        self._design = theta
        self._design_norm = self._normalized(theta)

    def _fit(self, batch_size: torch.Size, device=None) -> None:
        """Sizes the buffers to ``[*batch_size, dim]`` (broadcasting one design)."""
        theta = self._design
        if device is not None and theta.device != torch.device(device):
            theta = theta.to(device)
            self._set_buffers(theta)
        if theta.shape[:-1] == batch_size:
            return
        if theta.ndim != 1:
            raise ValueError(
                f"design batch shape {list(theta.shape[:-1])} does not match the env "
                f"batch size {list(batch_size)}: give one design [{self.space.dim}] or "
                f"[*batch_size, {self.space.dim}]"
            )
        self._set_buffers(theta.expand(*batch_size, self.space.dim).clone())

    def _containers(self):
        """Returns ``(container, base_env)`` or ``(None, None)`` when detached."""
        try:
            container = self.container
        except AttributeError:
            return None, None
        if container is None:
            return None, None
        return container, getattr(container, "base_env", container)

    def _maybe_sync(self) -> None:
        """Keeps the buffers sized and in agreement with the base env's design.

        On first use (once attached to an env): sizes the buffers, then pushes
        an explicit constructor design to a base env that has ``set_design``,
        or adopts the base env's ``design``. Afterwards, if the base env
        exposes ``design_version`` (bumped by its ``set_design``), a change
        made on the base env directly (e.g. ``env.set_design(...)``, which a
        ``TransformedEnv`` forwards to its base env) is adopted too.
        """
        if self._synced:
            if self._track:
                _, base = self._containers()
                version = getattr(base, "design_version", None)
                if version is not None and version != self._seen_version:
                    self._adopt(base)
                    self._seen_version = version
            return
        container, base = self._containers()
        if container is None:
            return
        self._synced = True
        self._fit(container.batch_size)
        self._track = _settable_base(base)
        if not self._track:
            return
        if self._explicit:
            base.set_design(self._design)
        else:
            self._adopt(base)
        self._seen_version = getattr(base, "design_version", None)

    def _adopt(self, base) -> None:
        current = getattr(base, "design", None)
        if current is None:
            return
        theta = self.space.validate(current, torch.float64).to(self._design.device)
        if theta.ndim == 1:
            theta = theta.expand_as(self._design).clone()
        if theta.shape == self._design.shape:
            self._set_buffers(theta)

    def set_container(self, container) -> None:
        super().set_container(container)
        self._synced = False
        self._track = False

    # ------------------------------------------------------------------ public API
    @property
    def design(self) -> torch.Tensor:
        """Current design(s), own units, float32 ``[*batch, dim]`` (a copy)."""
        self._maybe_sync()
        return self._design.float()

    def set_design(self, theta, env_ids=None) -> None:
        """Sets the design of all sub-envs or of ``env_ids``.

        Args:
            theta (tensor or sequence): own units; shape ``[dim]`` (broadcast
                to the targeted sub-envs), ``[len(env_ids), dim]`` or
                ``[*batch, dim]``. Validated with :meth:`DesignSpace.validate`.
            env_ids (sequence of int, LongTensor or bool mask, optional):
                indices along the first batch dimension; ``None`` means all.

        The new design is visible from the next step (or reset) on; the
        sub-envs are not reset.
        """
        self._maybe_sync()
        ids, values = resolve_design_update(
            self.space,
            theta,
            self._design.shape[:-1],
            env_ids,
            torch.float64,
            self._design.device,
        )
        _, base = self._containers()
        if self._track:
            base.set_design(values, ids)
        if ids is None:
            new = values.clone()
        else:
            new = self._design.clone()
            new[ids] = values
        self._set_buffers(new)
        if self._track:
            self._seen_version = getattr(base, "design_version", None)

    # ------------------------------------------------------------------ Transform hooks
    def _write(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._maybe_sync()
        if self._design_norm.shape[:-1] != tensordict.batch_size:
            self._fit(tensordict.batch_size)
        tensordict.set(self.out_key, self._design_norm.clone())
        return tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._write(tensordict_reset)

    def _reset_on_native_autoreset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return self._write(tensordict_reset)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._write(next_tensordict)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._write(tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        self._fit(observation_spec.shape, observation_spec.device)
        observation_spec[self.out_key] = Bounded(
            low=-1.0,
            high=1.0,
            shape=(*observation_spec.shape, self.space.dim),
            dtype=torch.float32,
            device=observation_spec.device,
        )
        return observation_spec

    def __repr__(self) -> str:
        label = self.space.name if self.space.name is not None else self.space.names
        return f"{type(self).__name__}(space={label!r}, out_key={self.out_key!r})"
