"""Batched Acrobot with link lengths and masses as design parameters."""

from __future__ import annotations

import math

import torch

from ecode.envs._batched import DesignEnvBase
from ecode.envs.design_space import DesignParameter, DesignSpace

__all__ = ["AcrobotEnv"]

_PI = math.pi


class AcrobotEnv(DesignEnvBase):
    """Gymnasium ``Acrobot-v1`` dynamics, batched in torch, one design per sub-env.

    The dynamics are gymnasium's ``"book"`` equations, integrated with one RK4
    step over ``dt=0.2``, angles wrapped to ``[-pi, pi]``, velocities clipped
    to ``4*pi`` and ``9*pi``, torque in {-1, 0, 1} and no torque noise,
    computed in float64 in the same operation order as gymnasium.

    The design is ``(link_length_1, link_length_2, link_mass_1, link_mass_2)``,
    each in ``[0.1, 2.0]``, default 1.0. Each link is a uniform rod: its centre
    of mass is at mid-link (``lc_i = 0.5 * l_i``) and its moment of inertia is
    ``I_i = m_i * l_i ** 2``, so the default design is exactly ``Acrobot-v1``
    (``lc = 0.5``, ``I = 1``). ``l_1`` replaces gymnasium's ``LINK_LENGTH_1``.

    Keys: ``"observation"`` float32 ``[N, 6]`` (cos t1, sin t1, cos t2, sin t2,
    dt1, dt2); ``"action"`` int64 ``[N]`` in {0, 1, 2} (torque -1, 0, +1);
    ``"reward"`` float32 ``[N, 1]``: -1 per step, 0 on the terminal step;
    ``"done"``, ``"terminated"``, ``"truncated"`` bool ``[N, 1]``. Sub-envs are
    truncated after ``max_episode_steps``; ``"_reset"`` resets only the masked
    sub-envs.

    Args:
        num_envs (int): number of sub-envs; the batch size is ``[num_envs]``.
        design (tensor or sequence, optional): shape ``[4]`` or ``[num_envs, 4]``,
            own units. Defaults to all ones (``Acrobot-v1``).
        max_episode_steps (int): truncation horizon.
        device (torch.device or str): device of the state and outputs.
        seed (int, optional): seed of the env's generator (``None``: random).

    Attributes:
        state (torch.Tensor): float64 ``[N, 4]`` physics state
            ``(theta1, theta2, dtheta1, dtheta2)``, writable.
        step_count (torch.Tensor): int64 ``[N]`` steps since each sub-env's reset.
        design_version (int): bumped by every :meth:`set_design`.

    Examples:
        >>> env = AcrobotEnv(num_envs=2, design=[[1.0, 1.0, 1.0, 1.0], [1.5, 0.5, 1.0, 2.0]], seed=0)
        >>> td = env.rollout(5)
        >>> td["next", "observation"].shape
        torch.Size([2, 5, 6])
        >>> td["next", "reward"][0, :, 0].tolist()
        [-1.0, -1.0, -1.0, -1.0, -1.0]
    """

    design_space = DesignSpace(
        [
            DesignParameter("link_length_1", low=0.1, high=2.0, default=1.0),
            DesignParameter("link_length_2", low=0.1, high=2.0, default=1.0),
            DesignParameter("link_mass_1", low=0.1, high=2.0, default=1.0),
            DesignParameter("link_mass_2", low=0.1, high=2.0, default=1.0),
        ],
        name="acrobot",
    )
    observation_size = 6
    num_actions = 3

    dt = 0.2
    gravity = 9.8
    MAX_VEL_1 = 4 * _PI
    MAX_VEL_2 = 9 * _PI

    def _apply_design(self, design: torch.Tensor) -> None:
        l1, l2, m1, m2 = design.unbind(-1)
        lc1, lc2 = 0.5 * l1, 0.5 * l2
        I1, I2 = m1 * l1**2, m2 * l2**2
        # Design-only sub-expressions of gymnasium's _dsdt, grouped exactly as
        # Python groups them there (left to right), so results are bitwise equal.
        self._m2 = m2
        self._d1_const = m1 * lc1**2  # + m2 * (...) + I1 + I2, see _dsdt
        self._lc2_sq = lc2**2
        self._l1_lc2 = l1 * lc2
        self._l1_sq_plus_lc2_sq = l1**2 + lc2**2
        self._two_l1_lc2 = 2 * l1 * lc2
        self._I1, self._I2 = I1, I2
        self._m2_lc2_sq = m2 * lc2**2
        self._m2_lc2_g = m2 * lc2 * self.gravity
        self._neg_m2_l1_lc2 = -m2 * l1 * lc2
        self._two_m2_l1_lc2 = 2 * m2 * l1 * lc2
        self._m1lc1_m2l1_g = (m1 * lc1 + m2 * l1) * self.gravity
        self._m2_l1_lc2 = m2 * l1 * lc2
        self._denominator_const = self._m2_lc2_sq + I2

    def _initial_state(self, n: int) -> torch.Tensor:
        # gymnasium stores the reset state as float32 (then integrates in
        # float64): round the same way so reset states are representable alike.
        return self._uniform(n, -0.1, 0.1).to(torch.float32).to(torch.float64)

    def _observation(self) -> torch.Tensor:
        s = self.state
        t1, t2 = s[:, 0], s[:, 1]
        return torch.stack((t1.cos(), t1.sin(), t2.cos(), t2.sin(), s[:, 2], s[:, 3]), dim=-1).to(torch.float32)

    def _dsdt(self, theta1, theta2, dtheta1, dtheta2, a):
        """Time derivative of the state; gymnasium's ``_dsdt`` (book dynamics)."""
        m2 = self._m2
        cos_t2 = torch.cos(theta2)
        sin_t2 = torch.sin(theta2)
        d1 = self._d1_const + m2 * (self._l1_sq_plus_lc2_sq + self._two_l1_lc2 * cos_t2) + self._I1 + self._I2
        d2 = m2 * (self._lc2_sq + self._l1_lc2 * cos_t2) + self._I2
        phi2 = self._m2_lc2_g * torch.cos(theta1 + theta2 - _PI / 2.0)
        phi1 = (
            self._neg_m2_l1_lc2 * dtheta2**2 * sin_t2
            - self._two_m2_l1_lc2 * dtheta2 * dtheta1 * sin_t2
            + self._m1lc1_m2l1_g * torch.cos(theta1 - _PI / 2)
            + phi2
        )
        ddtheta2 = (a + d2 / d1 * phi1 - self._m2_l1_lc2 * dtheta1**2 * sin_t2 - phi2) / (
            self._denominator_const - d2**2 / d1
        )
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return dtheta1, dtheta2, ddtheta1, ddtheta2

    def _advance(self, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s = self.state
        y0 = s.unbind(-1)
        a = action.reshape(-1).to(torch.float64) - 1.0  # torque in {-1, 0, 1}
        # One RK4 step over t = [0, dt], as gymnasium's rk4 (the torque is held).
        dt = self.dt
        dt2 = dt / 2.0
        k1 = self._dsdt(*y0, a)
        k2 = self._dsdt(*(y + dt2 * k for y, k in zip(y0, k1)), a)
        k3 = self._dsdt(*(y + dt2 * k for y, k in zip(y0, k2)), a)
        k4 = self._dsdt(*(y + dt * k for y, k in zip(y0, k3)), a)
        c = dt / 6.0
        t1, t2, dt1, dt2_ = (y + c * (q1 + 2 * q2 + 2 * q3 + q4) for y, q1, q2, q3, q4 in zip(y0, k1, k2, k3, k4))
        t1 = _wrap(t1)
        t2 = _wrap(t2)
        dt1 = dt1.clamp(-self.MAX_VEL_1, self.MAX_VEL_1)
        dt2_ = dt2_.clamp(-self.MAX_VEL_2, self.MAX_VEL_2)
        s.copy_(torch.stack((t1, t2, dt1, dt2_), dim=-1))
        # Acrobot-v1's termination rule is kept as-is (the free end of a
        # unit-length default acrobot above height 1.0): it does not scale
        # with the link lengths, so a longer acrobot reaches it more easily.
        terminated = -torch.cos(t1) - torch.cos(t2 + t1) > 1.0
        reward = terminated.to(torch.float32).sub_(1.0).unsqueeze(-1)  # -1, or 0 if terminal
        return terminated, reward


def _wrap(x: torch.Tensor) -> torch.Tensor:
    """gymnasium's ``wrap(x, -pi, pi)``: repeated +/- 2*pi until inside."""
    diff = _PI - (-_PI)
    while True:
        above = x > _PI
        if not bool(above.any()):
            break
        x = torch.where(above, x - diff, x)
    while True:
        below = x < -_PI
        if not bool(below.any()):
            break
        x = torch.where(below, x + diff, x)
    return x
