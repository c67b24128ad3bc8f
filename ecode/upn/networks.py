"""Universal Policy Network: one actor-critic on ``[observation, design]``.

The UPN is an ordinary PPO actor-critic whose input is the observation
concatenated with the normalised design θ (the ``"design"`` entry that
:class:`~ecode.envs.DesignConditioning` writes). Sharing one such network across
designs lets what is learned on one body warm-start the next.
"""
from __future__ import annotations

from collections.abc import Sequence

from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.data import Categorical as CategoricalSpec
from torchrl.data import OneHot, TensorSpec
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from ecode.upn.normalization import RunningNorm
from torch.distributions import Categorical

IN_KEYS = ("observation", "design")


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
) -> tuple[ProbabilisticActor, TensorDictModuleBase]:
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

    Returns:
        ``(actor, critic)``: a ``ProbabilisticActor`` writing ``"action"`` and
        ``"action_log_prob"``, and a ``ValueOperator`` writing ``"state_value"``.

    Examples:
        >>> from ecode.envs import make_env
        >>> env = make_env("cartpole", num_envs=4)
        >>> actor, critic = make_upn(env.observation_spec, env.action_spec)
        >>> td = critic(actor(env.reset()))
        >>> td["action"].shape, td["state_value"].shape
        (torch.Size([4]), torch.Size([4, 1]))
    """
    in_keys = list(in_keys)
    in_features = _feature_dim(observation_spec, in_keys)
    norm = None
    if normalize_observations:
        norm = TensorDictModule(
            RunningNorm(observation_spec[in_keys[0]].shape[-1]),
            in_keys=[in_keys[0]],
            out_keys=[f"{in_keys[0]}_normalized"],
        )
        in_keys = [f"{in_keys[0]}_normalized", *in_keys[1:]]

    def with_norm(module: TensorDictModuleBase) -> TensorDictModuleBase:
        return module if norm is None else TensorDictSequential(norm, module)
    num_cells = list(hidden_sizes)

    def mlp(out_features: int) -> MLP:
        return MLP(
            in_features=in_features,
            out_features=out_features,
            num_cells=num_cells,
            activation_class=activation,
        )

    if isinstance(action_spec, (CategoricalSpec, OneHot)):
        n_actions = action_spec.space.n
        logits = TensorDictModule(mlp(n_actions), in_keys=in_keys, out_keys=["logits"])
        actor = ProbabilisticActor(
            with_norm(logits),
            in_keys=["logits"],
            spec=action_spec,
            distribution_class=Categorical,
            return_log_prob=True,
        )
    else:
        action_dim = action_spec.shape[-1]
        # MLP concatenates its inputs only when called directly, so the param
        # extractor is a second TensorDictModule rather than an nn.Sequential stage.
        params = TensorDictSequential(
            TensorDictModule(mlp(2 * action_dim), in_keys=in_keys, out_keys=["params"]),
            TensorDictModule(NormalParamExtractor(), in_keys=["params"], out_keys=["loc", "scale"]),
        )
        actor = ProbabilisticActor(
            with_norm(params),
            in_keys=["loc", "scale"],
            spec=action_spec,
            distribution_class=TanhNormal,
            distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high},
            return_log_prob=True,
        )
    critic = with_norm(ValueOperator(mlp(1), in_keys=in_keys))
    _init_output_layers(actor, critic)
    return actor, critic


def _init_output_layers(actor: nn.Module, critic: nn.Module) -> None:
    """Small initial policy outputs (near-uniform / unit-scale actions), as in
    common PPO practice; hidden layers keep torch's default init."""
    for module, gain in ((actor, 0.01), (critic, 1.0)):
        last = [m for m in module.modules() if isinstance(m, nn.Linear)][-1]
        nn.init.orthogonal_(last.weight, gain=gain)
        nn.init.zeros_(last.bias)
