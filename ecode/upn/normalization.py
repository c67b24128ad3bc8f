"""Running observation normalisation that belongs to a policy.

TorchRL's ``VecNorm`` keeps its statistics in an env transform. ecode builds a
new env for every trial (a new design, a new compiled body), while the
statistics must follow the *policy*: one set for the shared UPN, one per
design for per-design policies. So the statistics live here, as buffers of a
module inside the UPN, saved and restored with its weights.
"""

from __future__ import annotations

import torch
from torch import nn


class RunningNorm(nn.Module):
    """Normalises inputs by a running mean and variance (merged batch by batch).

    ``forward`` only reads the statistics; the trainer calls :meth:`update` with
    each collected batch, after the PPO update that used the old statistics.

    Args:
        dim: size of the last input dimension.
        clip: normalised values are clipped to ``[-clip, clip]``.
        eps: added to the variance.

    Examples:
        >>> norm = RunningNorm(2)
        >>> norm.update(torch.tensor([[1.0, 10.0], [3.0, 30.0]]))
        >>> norm.mean.tolist()
        [2.0, 20.0]
        >>> norm(torch.tensor([[2.0, 20.0]])).tolist()
        [[0.0, 0.0]]
    """

    def __init__(self, dim: int, clip: float = 10.0, eps: float = 1e-8):
        super().__init__()
        self.clip, self.eps = clip, eps
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.mean) / torch.sqrt(self.var + self.eps)).clamp(-self.clip, self.clip)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of ``x`` (any leading dims) in place."""
        x = x.reshape(-1, x.shape[-1]).double()
        n = x.shape[0]
        batch_mean, batch_var = x.mean(0), x.var(0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.mean.double()
        mean = self.mean.double() + delta * (n / total)
        m2 = self.var.double() * self.count + batch_var * n + delta.pow(2) * self.count * n / total
        # In place: PPO's loss holds views of these buffers.
        self.mean.copy_(mean)
        self.var.copy_(m2 / total)
        self.count.copy_(total)
