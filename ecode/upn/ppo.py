"""One PPO policy and its update: the actor-critic, its loss, advantage module and optimiser.

This is the ``train()`` of Stable-Baselines3's split of PPO: given a collected
batch, compute GAE advantages and run ``ppo.epochs`` epochs of minibatch steps.
The trainer (:class:`~ecode.upn.PPOTrainer`) decides which policy learns from
which batch; the batch sources (:mod:`ecode.upn.sources`) collect the batches.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from tensordict import TensorDictBase
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from ecode.upn.config import PPOConfig
from ecode.upn.normalization import RunningNorm

__all__ = ["MAX_IMPORTANCE_RATIO", "PPOPolicy"]

MAX_IMPORTANCE_RATIO = 100.0  # the reference PPO-EWMA implementation's cap (TorchRL's ClipPPOLoss docs)


class PPOPolicy:
    """An actor-critic with its PPO loss (TorchRL's ``ClipPPOLoss``), ``GAE`` and Adam optimiser.

    Args:
        actor: a UPN actor from :func:`~ecode.upn.make_upn`.
        critic: its critic.
        cfg: the PPO settings (loss coefficients, learning rate, epochs, minibatch size).
        compile: run each minibatch's loss, backward and gradient clip through ``torch.compile`` as one graph.

    Examples:
        >>> from ecode.envs import make_env
        >>> from ecode.upn import make_upn
        >>> env = make_env("cartpole", num_envs=4, seed=0)
        >>> policy = PPOPolicy(*make_upn(env.observation_spec, env.action_spec), PPOConfig(epochs=1))
        >>> with torch.no_grad():
        ...     data = env.rollout(16, policy.actor, break_when_any_done=False)
        >>> losses, skipped = policy.update(data)
        >>> sorted(losses), skipped
        (['loss_critic', 'loss_objective'], 0)
    """

    def __init__(self, actor, critic, cfg: PPOConfig, compile: bool = False):
        self.actor, self.critic, self.config = actor, critic, cfg
        self.advantage = GAE(gamma=cfg.gamma, lmbda=cfg.lmbda, value_network=critic, average_gae=False)
        self.loss = ClipPPOLoss(
            actor,
            critic,
            clip_epsilon=cfg.clip_epsilon,
            entropy_bonus=cfg.entropy_coeff > 0,
            entropy_coeff=cfg.entropy_coeff,
            critic_coeff=cfg.critic_coeff,
            loss_critic_type="l2",
            normalize_advantage=True,
            # pi_theta / pi_behav capped (a no-op below the cap): a TanhNormal action near the clamp of
            # +-1 can have a log-prob far below zero, whose ratio overflows after a small policy change
            max_importance_ratio=MAX_IMPORTANCE_RATIO,
            functional=False,  # no target networks in PPO: the modules' own parameters, no per-call swap
        )
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=cfg.lr, fused=True)
        # what the loss reads from a batch once the advantage is computed
        keys = self.loss.tensor_keys
        self.loss_keys = sorted(
            {*actor.in_keys, *critic.in_keys, keys.action, keys.sample_log_prob, keys.advantage, keys.value_target},
            key=str,
        )
        norms = [m for m in actor.modules() if isinstance(m, RunningNorm)]
        self.obs_norm = norms[0] if norms else None
        self.params = list(self.loss.parameters())
        self.max_grad_norm = cfg.max_grad_norm
        # Dynamo breaks the graph at ``Tensor.backward()`` unless it traces autograd ops, and the fused
        # Adam step is not traceable: so one compiled graph for loss, backward and clip, and an eager step.
        self.compiled = compile
        self._backward = torch.compile(self._loss_backward) if compile else self._loss_backward

    def step(self, minibatch: TensorDictBase) -> tuple[dict[str, torch.Tensor], bool]:
        """One PPO minibatch step: loss, backward, gradient clip, Adam step.

        Returns the loss terms and whether the step was taken: a step whose gradient is not
        finite is skipped, as AMP's ``GradScaler`` skips one. ``ClipPPOLoss`` makes such gradients
        from a finite loss: an action that the ``TanhNormal`` policy saturates has a log-prob far
        below zero, so a small policy change overflows its probability ratio to ``inf``, and
        ``torch.min``'s backward multiplies that by the zero gradient of the clipped branch (NaN).
        """
        if self.compiled:
            with torch._dynamo.config.patch(trace_autograd_ops=True):
                terms, grad_norm = self._backward(minibatch)
        else:
            terms, grad_norm = self._backward(minibatch)
        taken = bool(torch.isfinite(grad_norm))
        if taken:
            self.optimizer.step()
        self.optimizer.zero_grad(set_to_none=True)
        return terms, taken

    def _loss_backward(self, minibatch: TensorDictBase) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """The loss of ``minibatch``, its gradients (clipped) in the parameters' ``.grad``; returns the loss
        terms and the gradient's norm before the clip."""
        out = self.loss(minibatch)
        loss = out["loss_objective"] + out["loss_critic"]
        if "loss_entropy" in out.keys():
            loss = loss + out["loss_entropy"]
        loss.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(self.params, self.max_grad_norm)
        return {k: v.detach() for k, v in out.items() if k.startswith("loss_")}, grad_norm

    def update(
        self,
        data: TensorDictBase,
        shuffles: Sequence[torch.Tensor] | None = None,
        after_epoch: Callable[[int], None] | None = None,
    ) -> tuple[dict[str, float], int]:
        """GAE, then ``ppo.epochs`` PPO epochs over ``data``, each on one shuffle.

        Epoch ``e`` uses ``shuffles[e]``, or a permutation drawn from torch's generator as the epoch starts
        (after the last epoch's steps: the first compiled step draws from the generator too, and this order
        keeps a run's numbers). ``after_epoch(e)`` is called after each epoch ``e = 1 .. epochs - 1``.
        Returns the last minibatch's loss terms and how many minibatch steps were skipped (:meth:`step`).
        """
        cfg = self.config
        with torch.no_grad():
            self.advantage(data)
        # Only the loss's keys, shuffled once per epoch and cut into contiguous
        # minibatches: one gather per epoch instead of one per minibatch.
        flat = data.reshape(-1).select(*self.loss_keys)
        n = flat.numel()
        minibatch = min(cfg.minibatch_size, n)
        skipped = 0
        for epoch in range(cfg.epochs):
            shuffled = flat[shuffles[epoch] if shuffles is not None else torch.randperm(n)]
            for lo in range(0, n, minibatch):
                losses, taken = self.step(shuffled[lo : lo + minibatch])
                skipped += not taken
            if after_epoch is not None and epoch + 1 < cfg.epochs:
                after_epoch(epoch + 1)
        if not all(bool(torch.isfinite(p).all()) for p in self.params):
            raise FloatingPointError(
                "PPO diverged: the policy's weights are no longer finite after an update; lower ppo.lr or "
                "ppo.max_grad_norm (the run's checkpoint holds the policy from before this trial)"
            )
        return {k: float(v) for k, v in losses.items()}, skipped

    def observe(self, data: TensorDictBase) -> None:
        """Update the observation statistics with a collected batch."""
        if self.obs_norm is not None:
            self.obs_norm.update(data["observation"])

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "optimizer": self.optimizer.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.optimizer.load_state_dict(state["optimizer"])
