"""PPO settings of the UPN trainer (mirrored by ``conf/ppo/*.yaml``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

SCORE_MODES = ("train", "train_started", "eval")
POLICY_MODES = ("shared", "per_design")
COLLECTORS = ("auto", "fast", "torchrl")
DISTRIBUTIONS = ("tanh_normal", "normal")  # the continuous policy's action distribution (ecode.upn.make_upn)
SCALE_FLOOR = 0.01  # the least scale of a continuous policy: tensordict's biased softplus's minimum


@dataclass
class PPOConfig:
    """Hyper-parameters of :class:`~ecode.upn.PPOTrainer`.

    A trial of ``S`` env steps runs ``S // frames_per_batch`` PPO iterations
    (so each batch holds between ``frames_per_batch`` and twice that many frames)
    on ``min(num_envs, S // min_steps_per_env)`` copies of the design (at least
    one; ``min_steps_per_env=None`` means the env's episode limit), so that
    episodes finish inside the trial and its score (the mean return of its last
    ``score_episodes`` completed episodes) is measured.

    ``score`` says which episodes score a trial: ``"train"``, the last
    ``score_episodes`` training episodes to end; ``"train_started"``, the last
    ``score_episodes`` to start among those that started at least an episode
    limit before the trial's end (so each ran to its end, and none was chosen
    for how it went; in trials shorter than that, as ``"train"``); ``"eval"``,
    ``eval_episodes`` deterministic episodes after training, counted in the
    trial's steps. ``"train"`` overrates policies whose episodes sometimes reach
    the time limit: sub-envs reset together, so those episodes end together, and
    a trial that ends soon after is scored mostly by them.

    ``collector`` picks how batches are gathered: ``"fast"``
    (:class:`~ecode.upn.collector.FastCollector`, on the env's own batched
    ``_step``), ``"torchrl"`` (TorchRL's ``Collector``; the same batches, slower)
    or ``"auto"`` (fast where the env allows it, i.e. no transforms besides
    :class:`~ecode.envs.DesignConditioning`).

    ``compile=True`` runs each minibatch's loss, backward and gradient clip
    through ``torch.compile`` as one graph (Adam's fused step stays eager),
    once per policy: worth it for the shared UPN, costly with per-design
    policies (each new policy compiles anew); ``"auto"`` compiles for the
    shared UPN only.

    ``overlap=True`` collects each next batch in a second process while this
    one runs the update (:class:`~ecode.upn.overlap.CollectorProcess`), one
    update behind the learner (PPO's ratio against the logged log-probs
    corrects for it), so that collection and update share two cores. Needs the
    fast collector. ``overlap_refresh=True`` (with ``overlap``) hands the
    collector the running update's weights after each epoch, each due at a
    rollout step fixed in advance: batch ``j+1``'s later steps act with weights
    up to ``(E-1)/E`` of update ``j`` newer, half an update's lag on average
    instead of one; the collector waits for a refresh not yet made.

    ``stagger`` is the fraction of each design's sub-envs whose first episode
    is cut short (truncated, so GAE bootstraps it) at a random age, uniform in
    ``[1, time limit)``, drawn from torch's generator as the trial starts. The
    sub-envs of a trial otherwise reset together, so in a trial of about one
    episode per sub-env no batch after the first holds an episode's first
    steps, and the policy can forget how to start. A cut episode is never
    scored. Needs the fast collector.

    ``init_scale`` is the continuous policy's initial action noise: the
    scale (std, before the tanh for ``distribution="tanh_normal"``) that an
    untrained network outputs. It is part of the network (a saved policy needs
    the same value to act the same). ``independent_scale``, ``distribution`` and
    ``orthogonal_init`` choose the policy's form (:func:`~ecode.upn.make_upn`).

    The docs' performance page gives the measurements behind each env's defaults.

    Examples:
        >>> cfg = PPOConfig(num_envs=8, frames_per_batch=256)
        >>> cfg.epochs
        4
    """

    num_envs: int = 256
    frames_per_batch: int = 4096
    min_steps_per_env: int | None = None
    epochs: int = 4
    minibatch_size: int = 2048
    lr: float = 1e-3
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.0
    critic_coeff: float = 0.5
    max_grad_norm: float = 0.5
    hidden_sizes: list[int] = field(default_factory=lambda: [64, 64, 64])
    normalize_observations: bool = False
    init_scale: float = 1.0
    independent_scale: bool = False
    distribution: str = "tanh_normal"
    orthogonal_init: bool = False
    reward_scale: float = 1.0
    score: str = "train"
    score_episodes: int = 10
    eval_episodes: int = 10
    collector: str = "auto"
    compile: bool | str = False
    overlap: bool = False
    overlap_refresh: bool = False
    stagger: float = 0.0

    def __post_init__(self):
        # Types are checked by OmegaConf when the config is composed (ecode.config registers this class as
        # the schema of ``ppo``); these are the checks of values and of settings that need each other.
        self._check_values()
        self._check_combinations()
        self.hidden_sizes = [int(h) for h in self.hidden_sizes]

    def _check_values(self) -> None:
        for name in ("num_envs", "frames_per_batch", "epochs", "minibatch_size", "score_episodes", "eval_episodes"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"ppo.{name}={value!r} is invalid: must be an integer >= 1")
        if self.min_steps_per_env is not None and (
            not isinstance(self.min_steps_per_env, int) or self.min_steps_per_env < 1
        ):
            raise ValueError(
                f"ppo.min_steps_per_env={self.min_steps_per_env!r} is invalid: "
                "must be null (= the env's episode limit) or an integer >= 1"
            )
        for name, choices in (("score", SCORE_MODES), ("collector", COLLECTORS), ("distribution", DISTRIBUTIONS)):
            if getattr(self, name) not in choices:
                raise ValueError(f"ppo.{name}={getattr(self, name)!r} is invalid: choose from {', '.join(choices)}")
        for name in ("reward_scale", "lr"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ppo.{name}={getattr(self, name)!r} is invalid: must be > 0")
        if not self.init_scale > SCALE_FLOOR:
            raise ValueError(
                f"ppo.init_scale={self.init_scale!r} is invalid: must be > {SCALE_FLOOR} (the scale's floor)"
            )
        if isinstance(self.stagger, bool) or not isinstance(self.stagger, (int, float)) or not 0 <= self.stagger <= 1:
            raise ValueError(f"ppo.stagger={self.stagger!r} is invalid: must be a fraction of sub-envs in [0, 1]")
        if self.compile not in (True, False, "auto"):
            raise ValueError(f"ppo.compile={self.compile!r} is invalid: choose from true, false, auto")

    def _check_combinations(self) -> None:
        if self.overlap and self.collector == "torchrl":
            raise ValueError(
                "ppo.overlap=true collects with ecode's FastCollector in a second process: "
                "it needs ppo.collector=fast or auto, got torchrl"
            )
        if self.overlap_refresh and not self.overlap:
            raise ValueError(
                "ppo.overlap_refresh=true refreshes the weights of ppo.overlap's collector process: "
                "it needs ppo.overlap=true"
            )
        if self.distribution == "normal" and self.collector == "torchrl":
            raise ValueError(
                "ppo.distribution=normal clips the actions the env gets in ecode's FastCollector: "
                "it needs ppo.collector=fast or auto, got torchrl"
            )
        if self.stagger and self.collector == "torchrl":
            raise ValueError(
                f"ppo.stagger={self.stagger} cuts episodes in ecode's FastCollector: "
                "it needs ppo.collector=fast or auto, got torchrl (or set ppo.stagger=0)"
            )

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_config(cls, node) -> PPOConfig:
        """The settings of a composed config's ``ppo`` node (an OmegaConf ``DictConfig``), interpolations resolved."""
        from omegaconf import OmegaConf

        return cls(**OmegaConf.to_container(node, resolve=True))

    @classmethod
    def for_env(cls, env: str, overrides: list[str] | tuple[str, ...] = ()) -> PPOConfig:
        """The PPO settings that ``python -m ecode.train env=<env> <overrides>`` runs with.

        Examples:
            >>> PPOConfig.for_env("hopper").overlap, PPOConfig.for_env("cartpole").epochs
            (True, 2)
        """
        from ecode.config import compose  # the config package imports this module

        return cls.from_config(compose([f"env={env}", *overrides]).ppo)

    def network_kwargs(self) -> dict:
        """The keyword arguments of :func:`~ecode.upn.make_upn` that these settings fix (a saved policy needs
        the same to load)."""
        return {
            "hidden_sizes": list(self.hidden_sizes),
            "normalize_observations": self.normalize_observations,
            "init_scale": self.init_scale,
            "independent_scale": self.independent_scale,
            "distribution": self.distribution,
            "orthogonal_init": self.orthogonal_init,
        }
