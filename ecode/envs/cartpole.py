"""Batched CartPole with the pole length as design parameter."""

from __future__ import annotations

import math

import torch

from ecode.envs._batched import DesignEnvBase
from ecode.envs.design_space import DesignParameter, DesignSpace

__all__ = ["CartPoleEnv"]


class CartPoleEnv(DesignEnvBase):
    """Gymnasium ``CartPole-v1`` dynamics, batched in torch, one design per sub-env.

    The dynamics are those of gymnasium's ``CartPoleEnv`` (explicit Euler,
    ``tau=0.02``, ``force_mag=10``, ``gravity=9.8``, cart mass 1, pole mass
    0.1, termination at 12 degrees or ``|x| > 2.4``, reset state uniform in
    ``[-0.05, 0.05]``), computed in float64 in the same operation order, so a
    sub-env at the default design follows gymnasium step for step. The design
    is ``pole_length``: gymnasium's ``length`` (half the pole's length), in
    ``[0.1, 3.0]``, default 0.5. The pole mass does not change with it.

    Keys: ``"observation"`` float32 ``[N, 4]`` (x, x_dot, theta, theta_dot);
    ``"action"`` int64 ``[N]`` in {0, 1} (0 pushes left, 1 right);
    ``"reward"`` float32 ``[N, 1]``; ``"done"``, ``"terminated"``,
    ``"truncated"`` bool ``[N, 1]``. Sub-envs are truncated after
    ``max_episode_steps`` steps; ``"_reset"`` resets only the masked sub-envs.

    Args:
        num_envs (int): number of sub-envs; the batch size is ``[num_envs]``.
        design (tensor or sequence, optional): pole length(s), shape ``[1]`` or
            ``[num_envs, 1]``, own units. Defaults to 0.5.
        reward_target (float): pole length that earns the largest shaped reward.
        reward_width (float): width of the shaped reward, > 0.
        shaped (bool): if ``True`` each step earns
            ``exp(-((pole_length - reward_target) / reward_width) ** 2)``, a
            design-dependent reward for co-design; if ``False`` each step earns
            1.0, as in ``CartPole-v1``.
        max_episode_steps (int): truncation horizon.
        device (torch.device or str): device of the state and outputs.
        seed (int, optional): seed of the env's generator (``None``: random).

    Attributes:
        state (torch.Tensor): float64 ``[N, 4]`` physics state, writable (e.g.
            ``env.state[0] = torch.tensor([...])`` to start from a given state).
        step_count (torch.Tensor): int64 ``[N]`` steps since each sub-env's reset.
        design_version (int): bumped by every :meth:`set_design`.

    Examples:
        >>> env = CartPoleEnv(num_envs=3, design=[[0.5], [1.0], [2.0]], seed=0)
        >>> td = env.rollout(10)
        >>> td["next", "observation"].shape
        torch.Size([3, 10, 4])
        >>> env.set_design([1.425], env_ids=[0])
        >>> env.design[:, 0].tolist()
        [1.4249999523162842, 1.0, 2.0]
    """

    design_space = DesignSpace(
        [DesignParameter("pole_length", low=0.1, high=3.0, default=0.5)],
        name="cartpole",
    )
    observation_size = 4
    num_actions = 2

    gravity = 9.8
    masscart = 1.0
    masspole = 0.1
    force_mag = 10.0
    tau = 0.02
    theta_threshold_radians = 12 * 2 * math.pi / 360
    x_threshold = 2.4

    def __init__(
        self,
        num_envs: int = 1,
        design=None,
        reward_target: float = 1.425,
        reward_width: float = 1.0,
        shaped: bool = True,
        max_episode_steps: int = 500,
        device="cpu",
        seed: int | None = None,
    ) -> None:
        reward_target, reward_width = float(reward_target), float(reward_width)
        if not (math.isfinite(reward_width) and reward_width > 0):
            raise ValueError(f"reward_width={reward_width} is invalid: must be > 0")
        if not math.isfinite(reward_target):
            raise ValueError(f"reward_target={reward_target} is invalid: must be finite")
        self.reward_target = reward_target
        self.reward_width = reward_width
        self.shaped = bool(shaped)
        self.total_mass = self.masspole + self.masscart
        super().__init__(
            num_envs,
            design,
            max_episode_steps=max_episode_steps,
            device=device,
            seed=seed,
        )
        self.register_buffer(
            "_force",
            torch.tensor([-self.force_mag, self.force_mag], dtype=torch.float64, device=self.device),
        )

    def _apply_design(self, design: torch.Tensor) -> None:
        length = design[:, 0].clone()
        self.length = length
        self.polemass_length = self.masspole * length
        if self.shaped:
            reward = torch.exp(-(((length - self.reward_target) / self.reward_width) ** 2))
        else:
            reward = torch.ones_like(length)
        self._reward = reward.to(torch.float32).unsqueeze(-1)

    def _initial_state(self, n: int) -> torch.Tensor:
        return self._uniform(n, -0.05, 0.05)

    def _observation(self) -> torch.Tensor:
        return self.state.to(torch.float32)

    def _advance(self, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        # Same expressions, in the same order, as gymnasium's CartPoleEnv.step.
        x, x_dot, theta, theta_dot = self.state.unbind(-1)
        force = self._force[action.reshape(-1)]
        costheta = torch.cos(theta)
        sintheta = torch.sin(theta)
        temp = (force + self.polemass_length * theta_dot.square() * sintheta) / self.total_mass
        thetaacc = (self.gravity * sintheta - costheta * temp) / (
            self.length * (4.0 / 3.0 - self.masspole * costheta.square() / self.total_mass)
        )
        xacc = temp - self.polemass_length * thetaacc * costheta / self.total_mass
        tau = self.tau
        new_x = x + tau * x_dot
        new_theta = theta + tau * theta_dot
        new_state = torch.stack((new_x, x_dot + tau * xacc, new_theta, theta_dot + tau * thetaacc), dim=-1)
        self.state.copy_(new_state)
        # |v| > t is exactly (v < -t or v > t).
        terminated = (new_x.abs() > self.x_threshold) | (new_theta.abs() > self.theta_threshold_radians)
        return terminated, self._reward.clone()
