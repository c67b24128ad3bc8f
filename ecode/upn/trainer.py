"""PPO training of the UPN on one design at a time (one *trial*).

Built from TorchRL's parts, in the shape of ``sota-implementations/ppo``: batches
come from a batched design-conditioned env (through ecode's
:class:`~ecode.upn.collector.FastCollector`, or TorchRL's ``Collector`` for envs
it cannot drive), ``GAE`` computes advantages and ``ClipPPOLoss`` gives the loss.
What TorchRL lacks and is written here: the policy bank (one UPN shared by all
designs, or one policy per design) and the per-trial bookkeeping (score, steps,
episodes).
"""
from __future__ import annotations

import copy
import functools
import math
import time
import warnings
from collections.abc import Callable, Hashable, Iterator, Sequence
from dataclasses import asdict, dataclass, field

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs import EnvBase, RewardScaling, RewardSum, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from ecode.envs.conditioning import DesignConditioning
from ecode.envs.failure import DesignFailure
from ecode.upn.collector import FastCollector, fast_collectable
from ecode.upn.config import POLICY_MODES, PPOConfig
from ecode.upn.networks import make_upn
from ecode.upn.normalization import RunningNorm
from ecode.upn.overlap import CollectorProcess

SHARED_KEY = "shared"
MAX_IMPORTANCE_RATIO = 100.0  # the reference PPO-EWMA implementation's cap (TorchRL's ClipPPOLoss docs)


@dataclass
class TrialResult:
    """What one call of :meth:`PPOTrainer.train` measured.

    ``score`` is the mean of ``episode_returns`` (the last completed training
    episodes, or the deterministic evaluation episodes when ``ppo.score=eval``);
    when no episode finished inside the trial it is the mean return of the
    episodes still running at its end, and ``episodes`` is 0. A trial whose
    design could not be simulated (:class:`~ecode.envs.DesignFailure`) has
    ``failed=True``, the reason in ``error`` and ``score=-inf``.
    ``skipped_steps`` counts the PPO minibatch steps skipped because their
    gradient was not finite (see ``_Policy.step``).

    Examples:
        >>> result = TrialResult(score=9.5, steps=512, episodes=2, episode_returns=[9.0, 10.0],
        ...                      iterations=2, num_envs=4, wall_time_s=0.1)
        >>> result.to_dict()["score"]
        9.5
    """

    score: float
    steps: int
    episodes: int
    episode_returns: list[float]
    iterations: int
    num_envs: int
    wall_time_s: float
    update_time_s: float = 0.0
    losses: dict[str, float] = field(default_factory=dict)
    skipped_steps: int = 0
    failed: bool = False
    error: str | None = None

    def to_dict(self) -> dict:
        return asdict(self)


class _Policy:
    """An actor-critic with its PPO loss, advantage module and optimiser."""

    def __init__(self, actor, critic, cfg: PPOConfig, compile: bool = False):
        self.actor, self.critic = actor, critic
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
        self.loss_keys = sorted({*actor.in_keys, *critic.in_keys, keys.action, keys.sample_log_prob,
                                 keys.advantage, keys.value_target}, key=str)
        norms = [m for m in actor.modules() if isinstance(m, RunningNorm)]
        self.obs_norm = norms[0] if norms else None
        self.params = list(self.loss.parameters())
        self.max_grad_norm = cfg.max_grad_norm
        # ppo.compile: the loss, its backward and the gradient clip as one compiled graph. Dynamo
        # breaks the graph at ``Tensor.backward()`` unless it traces autograd ops, and the fused Adam
        # step is not traceable at all. One graph plus an eager Adam step: 2.0x eager's speed per Hopper
        # minibatch, where the whole step compiled (in pieces) gave 1.55x (benchmarks/results/compile_update.md
        # now and at f0eeb51).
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


class PPOTrainer:
    """Trains and evaluates UPN policies, one design (trial) at a time.

    Args:
        env_fn: builds a design-conditioned env: ``env_fn(design=..., num_envs=...,
            seed=...)`` (for example ``functools.partial(ecode.envs.make_env, "cartpole")``).
        config: PPO settings.
        policy_mode: ``"shared"`` — one UPN whose weights and optimiser state carry
            over from trial to trial (ECoDe); ``"per_design"`` — an independent
            policy per design, resumed when the same design is trained again
            (HyperBand / RandomSearch baselines).
        seed: seeds network initialisation and the envs of each trial.

    Examples:
        >>> import functools
        >>> from ecode.envs import make_env
        >>> trainer = PPOTrainer(functools.partial(make_env, "cartpole"),
        ...                      PPOConfig(num_envs=4, frames_per_batch=256, min_steps_per_env=64))
        >>> result = trainer.train((0.5,), steps=512)
        >>> result.steps <= 512
        True
        >>> len(trainer.evaluate((0.5,), episodes=2))
        2
    """

    def __init__(
        self,
        env_fn: Callable[..., EnvBase],
        config: PPOConfig | None = None,
        policy_mode: str = "shared",
        seed: int = 0,
    ):
        if policy_mode not in POLICY_MODES:
            raise ValueError(f"policy_mode={policy_mode!r} is invalid: choose from {', '.join(POLICY_MODES)}")
        if torch.get_num_threads() > 1:
            warnings.warn(f"torch uses {torch.get_num_threads()} intra-op threads: the UPN's small MLPs gain little "
                          "from more than one, and on a busy 2-core machine two ran PPO 36-47x slower (ecode's "
                          "benchmarks/results/torch_threads*.md); call torch.set_num_threads(1) first, as "
                          "python -m ecode.train does by default (torch_threads=1)", stacklevel=2)
        self.env_fn = env_fn
        self.config = config or PPOConfig()
        self.policy_mode = policy_mode
        self.seed = int(seed)
        self.trials_run = 0
        #: called after every PPO iteration with its metrics (losses, frames, mean return of the
        #: episodes that ended in the batch); the run loop logs them
        self.on_iteration: Callable[[dict[str, float]], None] | None = None
        self._policies: dict[Hashable, _Policy] = {}
        self._start_states = None  # design_values' last (start design, states) and their reset
        self._worker: CollectorProcess | None = None  # ppo.overlap's collector process
        probe = env_fn(num_envs=1)
        self._specs = (probe.observation_spec.clone(), probe.full_action_spec["action"].clone())
        self.max_episode_steps = int(probe.base_env.max_episode_steps)
        transforms = getattr(probe.transform, "transforms", [probe.transform])
        self._space = next((t.space for t in transforms if isinstance(t, DesignConditioning)), None)
        probe.close()

    # -- policies ---------------------------------------------------------------
    def _key(self, design: Sequence[float], key: Hashable | None) -> Hashable:
        if self.policy_mode == "shared":
            return SHARED_KEY
        return tuple(float(v) for v in design) if key is None else key

    def policy(self, design: Sequence[float] = (), key: Hashable | None = None) -> _Policy:
        """The policy that trains/acts for ``design`` (created on first use)."""
        key = self._key(design, key)
        if key not in self._policies:
            # Each new policy's initial weights depend only on the seed and how
            # many policies exist, not on the global RNG stream.
            generator_state = torch.random.get_rng_state()
            torch.manual_seed(self.seed * 7919 + len(self._policies))
            actor, critic = make_upn(*self._specs, hidden_sizes=self.config.hidden_sizes,
                                     normalize_observations=self.config.normalize_observations,
                                     init_scale=self.config.init_scale)
            torch.random.set_rng_state(generator_state)
            compile = self.config.compile is True or (self.config.compile == "auto" and self.policy_mode == "shared")
            self._policies[key] = _Policy(actor, critic, self.config, compile=compile)
        return self._policies[key]

    def _env_kwargs(self, design, num_envs: int) -> dict:
        """``env_fn``'s arguments for a new trial's env (each trial's envs get their own seed)."""
        self.trials_run += 1
        return {"design": design, "num_envs": num_envs, "seed": self.seed * 1_000_003 + self.trials_run}

    def _make_env(self, design, num_envs: int, transforms: bool = True) -> TransformedEnv:
        """A new env for a trial; ``transforms`` adds the return sum and reward scaling
        (the fast collector does both itself)."""
        env = self.env_fn(**self._env_kwargs(design, num_envs))
        return self._add_transforms(env) if transforms else env

    def _collector_process(self) -> CollectorProcess:
        """The ``ppo.overlap`` worker, started on first use and kept for the trainer's life."""
        if self._worker is None:
            self._worker = CollectorProcess()
        return self._worker

    def close(self) -> None:
        """Stops the ``ppo.overlap`` collector process, if one was started."""
        if self._worker is not None:
            self._worker.close()
            self._worker = None

    def _add_transforms(self, env: TransformedEnv) -> TransformedEnv:
        env.append_transform(RewardSum())  # episode returns of the env's own reward, for scores
        if self.config.reward_scale != 1.0:
            env.append_transform(RewardScaling(loc=0.0, scale=self.config.reward_scale))  # what PPO learns from
        return env

    # -- training ---------------------------------------------------------------
    def plan(self, steps: int) -> tuple[int, int, int]:
        """``(iterations, num_envs, rollout_length)`` for a trial of ``steps``.

        The trial uses ``iterations * num_envs * rollout_length <= steps`` env steps
        (short of it by less than ``iterations * num_envs``).
        """
        cfg = self.config
        if steps < self.min_trial_steps:
            raise ValueError(
                f"a trial of {steps} steps is too small: it needs at least one PPO batch of "
                f"ppo.frames_per_batch={cfg.frames_per_batch} frames"
                + (f" plus {self.eval_reserve} evaluation steps" if self.eval_reserve else "")
            )
        train_steps = steps - self.eval_reserve
        iterations = train_steps // cfg.frames_per_batch
        # Each env gets iterations * floor(S / (iterations * n)) > S / n - iterations steps,
        # so n <= S / (min_steps_per_env + iterations) guarantees min_steps_per_env each.
        num_envs = max(1, min(cfg.num_envs, train_steps // (self.min_steps_per_env + iterations)))
        rollout_length = train_steps // (iterations * num_envs)
        return iterations, num_envs, rollout_length

    @property
    def min_steps_per_env(self) -> int:
        """Steps each env copy gets at least in a trial (so that its episodes can finish)."""
        return self.config.min_steps_per_env or self.max_episode_steps

    @property
    def eval_reserve(self) -> int:
        """Steps set aside in each trial for its evaluation episodes (0 unless ``ppo.score=eval``)."""
        return self.config.eval_episodes * self.max_episode_steps if self.config.score == "eval" else 0

    @property
    def min_trial_steps(self) -> int:
        """The smallest trial :meth:`train` accepts."""
        return self.config.frames_per_batch + self.eval_reserve

    def train(self, design: Sequence[float], steps: int, key: Hashable | None = None) -> TrialResult:
        """Train the policy of ``design`` (own units) for at most ``steps`` env steps."""
        return self.train_many([design], steps, [key])[0]

    def train_many(
        self, designs: Sequence[Sequence[float]], steps: int, keys: Sequence[Hashable] | None = None
    ) -> list[TrialResult]:
        """Train several designs at once, ``steps`` env steps each, in one batched env.

        Each design gets the sub-envs, steps and PPO iterations that :meth:`train`
        would give it alone; the sub-envs of all designs are stepped together (one
        design per group of sub-envs) and every PPO update learns from all of them.
        Only the shared UPN can train several designs at once.

        Returns one :class:`TrialResult` per design; ``wall_time_s`` and
        ``update_time_s`` are each design's equal share of the whole call.
        """
        start = time.perf_counter()
        cfg = self.config
        designs = [tuple(float(v) for v in d) for d in designs]
        keys = list(keys) if keys is not None else [None] * len(designs)
        if self.policy_mode != "shared" and len(designs) != 1:
            raise ValueError(
                f"policy_mode={self.policy_mode!r} trains one design at a time, got {len(designs)}: "
                "only the shared UPN trains several designs together"
            )
        k = len(designs)
        iterations, num_envs, rollout_length = self.plan(int(steps))
        policy = self.policy(designs[0], keys[0])
        episodes: list[list[tuple[int, float]]] = [[] for _ in designs]  # (start step, return) of each that ended
        starts = [[0] * num_envs for _ in designs]  # the step each sub-env's running episode started at
        env_design = torch.tensor(designs).repeat_interleave(num_envs, dim=0)
        cuts = self._first_cuts(k, num_envs)
        collect = {"rollout_length": rollout_length, "iterations": iterations, "reward_scale": cfg.reward_scale}
        if cuts is not None:
            collect["first_cut"] = cuts
        worker = env = None
        try:
            if cfg.overlap:  # the env lives in the collector process
                worker = self._collector_process()
                worker.open(self.env_fn, self._env_kwargs(env_design, k * num_envs), policy.actor, **collect)
            else:
                env = self._make_env(env_design, k * num_envs, transforms=False)
        except DesignFailure as failure:
            return self._recover(failure, designs, keys, steps, 0, num_envs, episodes, start)
        collector = None  # TorchRL's, which needs a shutdown
        if worker is not None:
            batches = self._overlapped(worker, policy, iterations, rollout_length)
        else:
            if cfg.collector == "fast" or (cfg.collector == "auto" and fast_collectable(env)):
                source = FastCollector(env, policy.actor, **collect)
            elif cuts is not None:
                env.close()
                raise ValueError(f"ppo.stagger={cfg.stagger} needs ecode's FastCollector, which cannot drive this "
                                 f"env (see ecode.upn.collector.check_fast_collectable): set ppo.stagger=0")
            else:
                self._add_transforms(env)
                frames_per_batch = k * num_envs * rollout_length
                source = collector = Collector(
                    env,
                    policy.actor,
                    frames_per_batch=frames_per_batch,
                    total_frames=iterations * frames_per_batch,
                    auto_register_policy_transforms=False,
                    trust_policy=True,
                    track_traj_ids=False,  # unused here, and ~20% of the collector's per-step cost
                )
            batches = ((data, functools.partial(self._update, policy, data)) for data in source)
        losses: dict[str, float] = {}
        update_time = 0.0
        skipped = 0  # minibatch steps whose gradient was not finite (see _Policy.step)
        done_iterations = 0
        failure = None
        try:
            for data, update in batches:
                groups = data.view(k, num_envs, rollout_length)
                finished = []
                for j in range(k):
                    episodes_j = _finished_episodes(groups[j], starts[j], done_iterations * rollout_length,
                                                    None if cuts is None else cuts[j * num_envs:(j + 1) * num_envs])
                    episodes[j].extend(episodes_j)
                    finished.extend(r for _, r in episodes_j)
                tick = time.perf_counter()
                losses, skipped_now = update()
                skipped += skipped_now
                policy.observe(data)
                update_time += time.perf_counter() - tick
                done_iterations += 1
                if self.on_iteration is not None:
                    metrics = {**losses, "skipped_steps": float(skipped_now), "frames": float(data.numel())}
                    if finished:
                        metrics["episode_return"] = sum(finished) / len(finished)
                    self.on_iteration(metrics)
        except DesignFailure as err:
            failure = err
        finally:
            if worker is not None:
                worker.close_trial()  # after any collection still running
            else:
                if collector is not None:
                    collector.shutdown()
                env.close()
        if failure is not None:
            # The batch being collected is lost; count it in full against each trial.
            consumed = (done_iterations + 1) * num_envs * rollout_length
            return self._recover(failure, designs, keys, steps, consumed, num_envs, episodes, start)
        results = []
        trained = iterations * num_envs * rollout_length
        for j, design in enumerate(designs):
            used = trained
            if cfg.score == "eval":
                scored, eval_steps = self._evaluate(policy, design, cfg.eval_episodes)
                used += eval_steps
            else:
                scored = []
                if cfg.score == "train_started":
                    scored = _with_room(episodes[j], iterations * rollout_length - self.max_episode_steps,
                                        cfg.score_episodes)
                scored = (scored or [r for _, r in episodes[j][-cfg.score_episodes:]]
                          or _running_returns(groups[j]))
            results.append(TrialResult(
                score=float(sum(scored) / len(scored)),
                steps=used,
                episodes=len(episodes[j]),
                episode_returns=[float(r) for r in scored],
                iterations=iterations,
                num_envs=num_envs,
                wall_time_s=0.0,
                update_time_s=update_time / k,
                losses=losses,
                skipped_steps=skipped,
            ))
        wall = (time.perf_counter() - start) / k
        for result in results:
            result.wall_time_s = wall
        return results

    def _first_cuts(self, k: int, num_envs: int) -> torch.Tensor | None:
        """``ppo.stagger``'s cuts for ``k`` groups of ``num_envs`` sub-envs: the last ``floor(stagger * num_envs)``
        of each group get an age in ``[1, time limit)``, drawn from torch's generator; the others 0 (never).
        None when nothing is cut (and nothing drawn, so runs without it keep their numbers)."""
        staggered = int(self.config.stagger * num_envs)
        if staggered == 0 or self.max_episode_steps < 2:
            return None
        cuts = torch.zeros(k, num_envs, dtype=torch.long)
        cuts[:, num_envs - staggered:] = torch.randint(1, self.max_episode_steps, (k, staggered))
        return cuts.reshape(-1)

    def _recover(self, failure, designs, keys, steps, consumed, num_envs, episodes, start) -> list[TrialResult]:
        """Results of a :meth:`train_many` call that a :class:`DesignFailure` cut short.

        The design that failed (known from the failing sub-env) is scored as a
        failure, with the steps it consumed. The others go on with what is left of
        their steps: together when the failing design is known, one at a time
        otherwise (so a failure that recurs is pinned on the right design).
        """
        k = len(designs)
        if k == 1:
            failed = {0}
        elif failure.sub_env is not None:
            failed = {failure.sub_env // num_envs}
        else:
            failed = set()
        survivors = [j for j in range(k) if j not in failed]
        remaining = int(steps) - consumed
        retried: dict[int, TrialResult] = {}
        if survivors and remaining >= self.min_trial_steps:
            groups = [survivors] if failed else [[j] for j in survivors]
            for group in groups:
                again = self.train_many([designs[j] for j in group], remaining, [keys[j] for j in group])
                retried.update(zip(group, again))
        wall = (time.perf_counter() - start) / k
        results = []
        for j in range(k):
            if j in failed:
                results.append(TrialResult(score=-math.inf, steps=consumed, episodes=len(episodes[j]),
                                           episode_returns=[], iterations=0, num_envs=num_envs,
                                           wall_time_s=wall, failed=True, error=str(failure)))
                continue
            later = retried.get(j)
            # a cut-short trial is scored by its last episodes to end, whatever ppo.score says
            returns = [r for _, r in episodes[j]] + (later.episode_returns if later else [])
            scored = returns[-self.config.score_episodes:]
            results.append(TrialResult(
                score=float(sum(scored) / len(scored)) if scored else -math.inf,
                steps=consumed + (later.steps if later else 0),
                episodes=len(episodes[j]) + (later.episodes if later else 0),
                episode_returns=scored,
                iterations=later.iterations if later else 0,
                num_envs=num_envs,
                wall_time_s=wall + (later.wall_time_s if later else 0.0),
                failed=later.failed if later else not scored,
                error=(later.error if later else None) or (None if scored else f"cut short: {failure}"),
            ))
        return results

    def _overlapped(self, worker: CollectorProcess, policy: _Policy, iterations: int,
                    rollout_length: int) -> Iterator[tuple[TensorDictBase, Callable[[], dict[str, float]]]]:
        """Yields each batch from ``worker`` with the call that runs its PPO update (``ppo.overlap``).

        Batch ``j+1`` is asked for before update ``j`` runs, with the weights
        from before it (those that collected batch ``j``'s successor in
        sequential PPO are one update newer) and with torch's generator state
        after update ``j``'s shuffles; both processes go on from that state, and
        this one continues from where the collection left it. With
        ``ppo.overlap_refresh`` update ``j`` also sends the weights after each
        of its epochs, due at the rollout steps :meth:`_refresh_steps` fixes.
        So the numbers depend on the seed alone, not on which process finishes
        first.
        """
        due = self._refresh_steps(rollout_length) if self.config.overlap_refresh else {}
        after_epoch = functools.partial(self._refresh, worker, policy, due) if due else None
        worker.submit(policy.actor.state_dict(), torch.get_rng_state())
        for j in range(iterations):
            data, rng = worker.result()
            torch.set_rng_state(rng)
            shuffles = [torch.randperm(data.numel()) for _ in range(self.config.epochs)]
            last = j + 1 == iterations
            if not last:
                worker.submit(policy.actor.state_dict(), torch.get_rng_state(), list(due.values()))
            yield data, functools.partial(self._update, policy, data, shuffles,
                                          after_epoch=None if last else after_epoch)

    def _refresh_steps(self, rollout_length: int) -> dict[int, int]:
        """``ppo.overlap_refresh``'s schedule: ``{epoch e: rollout step}``, the weights after ``e`` of the update's
        ``E`` epochs acting from step ``ceil(e * T / E)`` of the next batch's ``T`` (the epochs whose step falls
        inside the rollout)."""
        epochs = self.config.epochs
        steps = {e: -(-e * rollout_length // epochs) for e in range(1, epochs)}
        return {e: t for e, t in steps.items() if t < rollout_length}

    @staticmethod
    def _refresh(worker: CollectorProcess, policy: _Policy, due: dict[int, int], epoch: int) -> None:
        if epoch in due:
            worker.refresh(policy.actor)

    def _update(self, policy: _Policy, data: TensorDictBase, shuffles: Sequence[torch.Tensor] | None = None,
                after_epoch: Callable[[int], None] | None = None) -> tuple[dict[str, float], int]:
        """GAE, then ``ppo.epochs`` PPO epochs over ``data``, each on one shuffle: ``shuffles[epoch]``, or
        drawn as the epoch starts (after the last epoch's steps: the first compiled step draws from the
        generator too, and this order keeps the numbers of runs made before ``ppo.overlap`` existed).
        ``after_epoch(e)`` is called after each epoch ``e = 1 .. epochs - 1``.
        Returns the last minibatch's loss terms and how many minibatch steps were skipped (``_Policy.step``)."""
        cfg = self.config
        with torch.no_grad():
            policy.advantage(data)
        # Only the loss's keys, shuffled once per epoch and cut into contiguous
        # minibatches: one gather per epoch instead of one per minibatch.
        flat = data.reshape(-1).select(*policy.loss_keys)
        n = flat.numel()
        minibatch = min(cfg.minibatch_size, n)
        skipped = 0
        for epoch in range(cfg.epochs):
            shuffled = flat[shuffles[epoch] if shuffles is not None else torch.randperm(n)]
            for lo in range(0, n, minibatch):
                losses, taken = policy.step(shuffled[lo:lo + minibatch])
                skipped += not taken
            if after_epoch is not None and epoch + 1 < cfg.epochs:
                after_epoch(epoch + 1)
        if not all(bool(torch.isfinite(p).all()) for p in policy.params):
            raise FloatingPointError(
                "PPO diverged: the policy's weights are no longer finite after an update; lower ppo.lr or "
                "ppo.max_grad_norm (the run's checkpoint holds the policy from before this trial)"
            )
        return {k: float(v) for k, v in losses.items()}, skipped

    # -- evaluation -------------------------------------------------------------
    @torch.no_grad()
    def design_values(self, designs: Sequence[Sequence[float]], start_design: Sequence[float],
                      states: int = 32) -> list[float]:
        """The shared critic's value ``V(s, θ)`` of each design, averaged over start states.

        The start states are ``states`` resets of ``start_design`` (a fixed env
        seed, so the same call gives the same values); each design's value is
        the critic's on those observations with the design entry replaced by
        it, as Coadaptation (Luck et al., 2020) evaluates designs on states
        from its replay buffer. Values are in the units PPO learns from
        (``ppo.reward_scale`` applied).
        """
        if self.policy_mode != "shared" or self._space is None:
            raise ValueError("design_values needs the shared UPN (policy_mode=shared) and an env with "
                             "a DesignConditioning transform")
        key = (tuple(float(v) for v in start_design), states)
        if self._start_states is None or self._start_states[0] != key:  # a swarm asks many times per start design
            env = self.env_fn(design=key[0], num_envs=states, seed=self.seed * 1_000_003)
            try:
                self._start_states = (key, env.reset())
            finally:
                env.close()
        start = self._start_states[1]
        k = len(designs)
        theta = self._space.normalize(torch.tensor([list(map(float, d)) for d in designs], dtype=torch.float64))
        critic = self.policy().critic
        batch = start.select(*critic.in_keys).unsqueeze(0).expand(k, states).clone()
        batch["design"] = theta.clamp(-1.0, 1.0).unsqueeze(1).expand(k, states, theta.shape[-1])
        values = critic(batch)["state_value"].reshape(k, states)
        return values.mean(1).tolist()

    def weights(self, design: Sequence[float] = (), key: Hashable | None = None) -> dict:
        """A copy of the actor and critic weights (and observation statistics) of a policy."""
        policy = self.policy(design, key)
        return copy.deepcopy({"actor": policy.actor.state_dict(), "critic": policy.critic.state_dict()})

    def evaluate(self, design: Sequence[float], episodes: int = 10, key: Hashable | None = None,
                 weights: dict | None = None) -> list[float]:
        """Returns of ``episodes`` deterministic (mode-action) episodes of ``design``.

        With ``weights`` (from :meth:`weights`) the policy acts with those for the
        evaluation, and gets its own back afterwards.
        """
        policy = self.policy(design, key)
        own = self.weights(design, key) if weights is not None else None
        try:
            if weights is not None:
                policy.actor.load_state_dict(weights["actor"])
                policy.critic.load_state_dict(weights["critic"])
            returns, _ = self._evaluate(policy, design, episodes)
        finally:
            if own is not None:
                policy.actor.load_state_dict(own["actor"])
                policy.critic.load_state_dict(own["critic"])
        return returns

    @torch.no_grad()
    def _evaluate(self, policy: _Policy, design, episodes: int) -> tuple[list[float], int]:
        """Run one episode in each of ``episodes`` envs; returns (returns, steps used)."""
        env = self._make_env(design, episodes)
        td = env.reset()
        total = torch.zeros(episodes)
        running = torch.ones(episodes, dtype=torch.bool)
        steps = 0
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            for _ in range(self.max_episode_steps):
                td = env.step(policy.actor(td))
                steps += int(running.sum())
                # episode_reward sums the env's own reward (before any reward_scale)
                total = torch.where(running, td["next", "episode_reward"].reshape(episodes), total)
                running &= ~td["next", "done"].reshape(episodes)
                if not running.any():
                    break
                td = td["next"]
        env.close()
        return total.tolist(), steps

    # -- state ------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "policy_mode": self.policy_mode,
            "trials_run": self.trials_run,
            "policies": {key: p.state_dict() for key, p in self._policies.items()},
        }

    def load_state_dict(self, state: dict) -> None:
        if state["policy_mode"] != self.policy_mode:
            raise ValueError(
                f"checkpoint holds policy_mode={state['policy_mode']!r} but this trainer uses {self.policy_mode!r}"
            )
        self._policies.clear()
        for key, policy_state in state["policies"].items():
            self.policy(key=key).load_state_dict(policy_state)
        self.trials_run = state["trials_run"]


def _finished_episodes(data: TensorDictBase, starts: list[int], offset: int,
                       cuts: torch.Tensor | None = None) -> list[tuple[int, float]]:
    """``(start step, return)`` of the episodes that ended in a batch of shape ``[env, time]``, in time order.

    Steps count from the trial's start; ``offset`` is the batch's first step and ``starts[e]`` the step sub-env
    ``e``'s running episode started at, updated here as episodes end. A first episode that ended unterminated
    after exactly ``cuts[e]`` steps was cut short (``ppo.stagger``) and is left out.
    """
    done = data["next", "done"].reshape(data.shape).transpose(0, 1)  # [time, env]
    returns = data["next", "episode_reward"].reshape(data.shape).transpose(0, 1)[done].tolist()
    terminated = data["next", "terminated"].reshape(data.shape).transpose(0, 1)[done].tolist()
    cuts = None if cuts is None else cuts.tolist()
    episodes = []
    for (t, e), r, ended in zip(done.nonzero().tolist(), returns, terminated):  # time-major: in order
        end = offset + t + 1
        if not (cuts is not None and starts[e] == 0 and end == cuts[e] and not ended):
            episodes.append((starts[e], r))
        starts[e] = end
    return episodes


def _with_room(episodes: list[tuple[int, float]], latest_start: int, n: int) -> list[float]:
    """Returns of the ``n`` episodes that started last among those that started by ``latest_start`` (and of all
    that started at the same step as the ``n``-th of them: ties are not broken by anything an episode did).

    With ``latest_start`` an episode limit before the trial's end, each of these episodes finished whatever its
    length, and which are chosen depends on when they started (on the episodes before them), not on how they went.
    The last ``n`` episodes to *finish* are not so chosen: sub-envs reset together at a trial's start, so the
    episodes that reach the time limit end together, and a trial that ends soon after such a burst is scored
    mostly by its time-limit episodes (``benchmarks/results/score_bias.md``).
    """
    eligible = [(start, r) for start, r in episodes if start <= latest_start]
    if not eligible:
        return []
    cut = sorted(start for start, _ in eligible)[-n:][0]
    return [r for start, r in eligible if start >= cut]


def _running_returns(data: TensorDictBase) -> list[float]:
    """Returns so far of the episodes still running at the end of a batch."""
    return data["next", "episode_reward"][..., -1, 0].reshape(-1).tolist()
