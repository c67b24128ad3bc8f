"""Universal Policy Network: one actor-critic on ``[observation, design]``.

The UPN is an ordinary PPO actor-critic whose input is the observation
concatenated with the normalised design θ (the ``"design"`` entry that
:class:`~ecode.envs.DesignConditioning` writes). Sharing one such network across
designs lets what is learned on one body warm-start the next.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from tensordict.nn.distributions import AddStateIndependentNormalScale
from torch import nn
from torch.distributions import Categorical
from torchrl.data import Categorical as CategoricalSpec
from torchrl.data import OneHot, TensorSpec
from torchrl.modules import MLP, IndependentNormal, ProbabilisticActor, TanhNormal

from ecode.upn.config import DISTRIBUTIONS, SCALE_FLOOR
from ecode.upn.normalization import RunningNorm

IN_KEYS = ("observation", "design")
#: action distributions whose samples may leave the action box (the env gets them clipped)
UNBOUNDED_DISTRIBUTIONS = (IndependentNormal,)
#: the modules that turn a continuous actor's trunk output into ``(loc, scale)``
SCALE_HEADS = (NormalParamExtractor, AddStateIndependentNormalScale)


class UPNTrunk(nn.Module):
    """An MLP on ``[observation, *conditions]``, the observation normalised first if a norm is given.

    Actor and critic each have a trunk; with observation normalisation they
    share one :class:`~ecode.upn.normalization.RunningNorm`.

    Examples:
        >>> from torchrl.modules import MLP
        >>> trunk = UPNTrunk(MLP(in_features=5, out_features=2, num_cells=[8]))
        >>> trunk(torch.zeros(3, 4), torch.zeros(3, 1)).shape
        torch.Size([3, 2])
    """

    def __init__(self, mlp: nn.Module, norm: RunningNorm | None = None):
        super().__init__()
        self.mlp, self.norm = mlp, norm

    def forward(self, observation: torch.Tensor, *conditions: torch.Tensor) -> torch.Tensor:
        if self.norm is not None:
            observation = self.norm(observation)
        return self.mlp(observation, *conditions)


class UPNSampler:
    """Samples a UPN actor on plain tensors, as the actor does under ``ExplorationType.RANDOM``.

    The same trunk, parameter split, distribution class and keyword arguments as
    the ``ProbabilisticActor`` that :func:`make_upn` builds, and the same draw
    (``rsample`` where the distribution has it, else ``sample``), without the
    TensorDict calls: what :class:`~ecode.upn.collector.FastCollector` calls at
    every step. Returns ``(action, log_prob)``.

    Examples:
        >>> from ecode.envs import make_env
        >>> env = make_env("hopper", num_envs=3)
        >>> actor, _ = make_upn(env.observation_spec, env.action_spec)
        >>> td = env.reset()
        >>> action, log_prob = UPNSampler(actor)(td["observation"], td["design"])
        >>> action.shape, log_prob.shape
        (torch.Size([3, 3]), torch.Size([3]))
    """

    def __init__(self, actor: nn.Module):
        trunks = [m for m in actor.modules() if isinstance(m, UPNTrunk)]
        if len(trunks) != 1:
            raise ValueError(f"UPNSampler needs an actor built by make_upn (one UPNTrunk), got {type(actor).__name__}")
        self.trunk = trunks[0]
        # the module that maps the trunk's output to (loc, scale), None for a categorical actor
        self.split = next((m for m in actor.modules() if isinstance(m, SCALE_HEADS)), None)
        prob = actor.module[-1]
        self.distribution_class, self.distribution_kwargs = prob.distribution_class, prob.distribution_kwargs
        #: whether samples may leave the action box (``distribution="normal"``), so the env needs them clipped
        self.unbounded = samples_leave_box(actor)

    def __call__(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.trunk(*inputs)
        if self.split is None:
            dist = self.distribution_class(logits=out, **self.distribution_kwargs)
        else:
            loc, scale = self.split(out)
            dist = self.distribution_class(loc=loc, scale=scale, **self.distribution_kwargs)
        action = dist.rsample() if dist.has_rsample else dist.sample()
        return action, dist.log_prob(action)


def samples_leave_box(actor: nn.Module) -> bool:
    """Whether a UPN actor's actions may leave the action box (``distribution="normal"``): the env then gets them
    clipped, while PPO learns from the sample."""
    return actor.module[-1].distribution_class in UNBOUNDED_DISTRIBUTIONS


def action_box(action_spec: TensorSpec) -> tuple[torch.Tensor, torch.Tensor] | None:
    """``(low, high)`` of a continuous action spec, None for a discrete one."""
    space = getattr(action_spec, "space", None)
    return (space.low, space.high) if hasattr(space, "low") else None


def _feature_dim(env_spec, keys: Sequence[str]) -> int:
    return sum(env_spec[key].shape[-1] for key in keys)


def make_upn(
    observation_spec,
    action_spec: TensorSpec,
    *,
    hidden_sizes: Sequence[int] = (64, 64, 64),
    activation: type[nn.Module] = nn.Tanh,
    in_keys: Sequence[str] = IN_KEYS,
    normalize_observations: bool = False,
    init_scale: float = 1.0,
    independent_scale: bool = False,
    distribution: str = "tanh_normal",
    orthogonal_init: bool = False,
) -> tuple[ProbabilisticActor, TensorDictModule]:
    """Build the UPN actor and critic for an env's specs.

    The actor is categorical for a discrete action spec (``Categorical`` or
    ``OneHot``) and a TanhNormal over the action box otherwise. Both networks are
    MLPs (``hidden_sizes``, 3×64 by default) that read every key in ``in_keys``
    and concatenate them.

    Args:
        observation_spec: the env's observation spec (must hold ``in_keys``).
        action_spec: the env's action spec (its last dim is the action size).
        hidden_sizes: widths of the hidden layers.
        activation: activation class between layers.
        in_keys: observation keys the networks read, concatenated in this order.
        normalize_observations: put a :class:`~ecode.upn.normalization.RunningNorm`
            (shared by actor and critic) on ``in_keys[0]``; the trainer updates it.
        init_scale: the TanhNormal's scale (std before the tanh) at initialisation,
            for continuous actions: ``NormalParamExtractor``'s biased softplus maps
            an output of 0, which the small initial output layer gives, to it; the
            scale never falls below ``SCALE_FLOOR`` (0.01, the softplus's minimum).
        independent_scale: for continuous actions, learn the scale as one parameter per action
            dimension that does not depend on the input (tensordict's ``AddStateIndependentNormalScale``,
            as Stable-Baselines3's and TorchRL's MuJoCo PPO do), instead of as a second output of the
            network; it starts at ``init_scale`` and stays at or above ``SCALE_FLOOR``.
        distribution: for continuous actions, ``"tanh_normal"`` (a TanhNormal squashed into the
            action box) or ``"normal"`` (a Gaussian whose samples may leave the box: the collector
            clips what the env gets, as Stable-Baselines3 does, and PPO learns from the sample).
        orthogonal_init: initialise the hidden layers orthogonally (see :func:`init_layers`).

    Returns:
        ``(actor, critic)``: a ``ProbabilisticActor`` writing ``"action"`` and
        ``"action_log_prob"``, and a ``TensorDictModule`` writing ``"state_value"``.

    Examples:
        >>> from ecode.envs import make_env
        >>> env = make_env("cartpole", num_envs=4)
        >>> actor, critic = make_upn(env.observation_spec, env.action_spec)
        >>> td = critic(actor(env.reset()))
        >>> td["action"].shape, td["state_value"].shape
        (torch.Size([4]), torch.Size([4, 1]))
    """
    if not init_scale > SCALE_FLOOR:
        raise ValueError(f"init_scale={init_scale!r} is invalid: must be > {SCALE_FLOOR} (the scale's floor)")
    in_keys = list(in_keys)
    in_features = _feature_dim(observation_spec, in_keys)
    norm = RunningNorm(observation_spec[in_keys[0]].shape[-1]) if normalize_observations else None
    num_cells = list(hidden_sizes)

    def trunk(out_features: int) -> UPNTrunk:
        return UPNTrunk(
            MLP(in_features=in_features, out_features=out_features, num_cells=num_cells, activation_class=activation),
            norm,
        )

    if isinstance(action_spec, (CategoricalSpec, OneHot)):
        n_actions = action_spec.space.n
        actor = ProbabilisticActor(
            TensorDictModule(trunk(n_actions), in_keys=in_keys, out_keys=["logits"]),
            in_keys=["logits"],
            spec=action_spec,
            distribution_class=Categorical,
            return_log_prob=True,
        )
    else:
        action_dim = action_spec.shape[-1]
        if independent_scale:
            outputs = action_dim
            head = AddStateIndependentNormalScale(
                action_dim, scale_mapping="exp", scale_lb=SCALE_FLOOR, init_value=math.log(init_scale)
            )
        else:
            outputs = 2 * action_dim
            head = NormalParamExtractor(scale_mapping=f"biased_softplus_{float(init_scale)}")
        params = TensorDictSequential(
            TensorDictModule(trunk(outputs), in_keys=in_keys, out_keys=["params"]),
            TensorDictModule(head, in_keys=["params"], out_keys=["loc", "scale"]),
        )
        if distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution={distribution!r} is invalid: choose from {', '.join(DISTRIBUTIONS)}")
        if distribution == "tanh_normal":
            dist_class, dist_kwargs = TanhNormal, {"low": action_spec.space.low, "high": action_spec.space.high}
        else:
            dist_class, dist_kwargs = IndependentNormal, {"tanh_loc": False}
        actor = ProbabilisticActor(
            params,
            in_keys=["loc", "scale"],
            spec=action_spec,
            distribution_class=dist_class,
            distribution_kwargs=dist_kwargs,
            return_log_prob=True,
        )
    critic = TensorDictModule(trunk(1), in_keys=in_keys, out_keys=["state_value"])
    init_layers(actor, critic, orthogonal_hidden=orthogonal_init)
    return actor, critic


def init_layers(actor: nn.Module, critic: nn.Module, orthogonal_hidden: bool = False) -> None:
    """Small initial policy outputs (near-uniform / unit-scale actions), as in common PPO practice: each
    network's last layer orthogonal with gain 0.01 (actor) or 1 (critic), zero bias. Hidden layers keep
    torch's default init, or with ``orthogonal_hidden`` get orthogonal weights of gain sqrt(2) and zero biases
    (Stable-Baselines3's and CleanRL's init)."""
    for module, gain in ((actor, 0.01), (critic, 1.0)):
        layers = [m for m in module.modules() if isinstance(m, nn.Linear)]
        if orthogonal_hidden:
            for layer in layers[:-1]:
                nn.init.orthogonal_(layer.weight, gain=math.sqrt(2))
                nn.init.zeros_(layer.bias)
        nn.init.orthogonal_(layers[-1].weight, gain=gain)
        nn.init.zeros_(layers[-1].bias)
