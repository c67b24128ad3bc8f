"""PPO training of the UPN on one design at a time (one *trial*).

Built from TorchRL's parts, in the shape of ``sota-implementations/ppo`` and of
Stable-Baselines3's split of PPO: a batch source collects
(:mod:`ecode.upn.sources`, SB3's ``collect_rollouts``), :class:`~ecode.upn.ppo.PPOPolicy`
learns from each batch (``train``), :mod:`ecode.upn.scoring` scores the trial,
and :meth:`PPOTrainer.evaluate` plays deterministic episodes (``evaluate_policy``).
What TorchRL lacks and is written here: the policy bank (one UPN shared by all
designs, or one policy per design) and the per-trial bookkeeping (score, steps,
episodes, failures).
"""

from __future__ import annotations

import copy
import functools
import math
import time
import warnings
from collections.abc import Callable, Hashable, Sequence
from dataclasses import asdict, dataclass, field

import torch
from torchrl.envs import EnvBase, RewardScaling, RewardSum, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from ecode.checkpoint import rng_state, set_rng_state
from ecode.envs.conditioning import DesignConditioning
from ecode.envs.failure import DesignFailure
from ecode.upn.collector import fast_collectable
from ecode.upn.config import POLICY_MODES, PPOConfig
from ecode.upn.networks import action_box, make_upn, samples_leave_box
from ecode.upn.overlap import CollectorProcess
from ecode.upn.ppo import PPOPolicy
from ecode.upn.scoring import Episode, EpisodeLog, score_trial
from ecode.upn.sources import BatchSource, InProcessSource, OverlappedSource, TorchRLSource

__all__ = ["SHARED_KEY", "LearnStats", "PPOTrainer", "TrialResult"]

SHARED_KEY = "shared"
#: what identifies a trial group in its progress snapshots
GROUP_KEYS = ("designs", "steps", "keys")


@dataclass
class LearnStats:
    """What :meth:`PPOTrainer.learn` adds up over a trial group's PPO iterations."""

    update_time_s: float = 0.0
    skipped_steps: int = 0
    losses: dict[str, float] = field(default_factory=dict)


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
    gradient was not finite (see :meth:`~ecode.upn.ppo.PPOPolicy.step`).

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
        device: where the networks, the PPO update and the batches live (``"cpu"``, ``"cuda"``); off the CPU,
            ``env_fn`` is also called with ``device=`` (on ``backend="warp"`` the physics runs there too).
            ``ppo.overlap`` needs the CPU.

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
        device: str | torch.device = "cpu",
    ):
        if policy_mode not in POLICY_MODES:
            raise ValueError(f"policy_mode={policy_mode!r} is invalid: choose from {', '.join(POLICY_MODES)}")
        if torch.get_num_threads() > 1:
            warnings.warn(
                f"torch uses {torch.get_num_threads()} intra-op threads: the UPN's small MLPs gain little "
                "from more than one, and threads that wait for busy cores slow PPO down many times over; "
                "call torch.set_num_threads(1) first, as python -m ecode.train does by default (torch_threads=1)",
                stacklevel=2,
            )
        self.env_fn = env_fn
        self.config = config or PPOConfig()
        self.policy_mode = policy_mode
        self.seed = int(seed)
        #: where the networks, the update and the batches live; envs are built with ``device=`` unless it is the CPU
        self.device = torch.device(device)
        if self.config.overlap and self.device.type != "cpu":
            raise ValueError(
                f"ppo.overlap=true collects in a second process on the CPU: it needs device=cpu, not {device}"
            )
        self.trials_run = 0
        #: called after every PPO iteration with its metrics (losses, frames, mean return of the
        #: episodes that ended in the batch); the run loop logs them
        self.on_iteration: Callable[[dict[str, float]], None] | None = None
        #: called inside a trial group, at most every ``checkpoint_interval_s`` seconds of it, with the group's
        #: :meth:`progress` snapshot; the run loop checkpoints it (see :meth:`resume_group`)
        self.on_checkpoint: Callable[[dict], None] | None = None
        self.checkpoint_interval_s = 60.0
        self._resume: dict | None = None  # a progress snapshot the next matching trial group goes on from
        self._depth = 0  # nested train_many calls (a failure's retries run inside the group they retry)
        self._last_checkpoint = 0.0  # when the running group last checkpointed (or started)
        self._policies: dict[Hashable, PPOPolicy] = {}
        self._start_states = None  # design_values' last (start design, states) and their reset
        self._worker: CollectorProcess | None = None  # ppo.overlap's collector process
        probe = env_fn(num_envs=1, **self._device_kwargs())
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

    @property
    def policies(self) -> dict[Hashable, PPOPolicy]:
        """The policies made so far, by key (:data:`SHARED_KEY` for the shared UPN, else a design or config id)."""
        return dict(self._policies)

    def policy(self, design: Sequence[float] = (), key: Hashable | None = None) -> PPOPolicy:
        """The policy that trains/acts for ``design`` (created on first use)."""
        key = self._key(design, key)
        if key not in self._policies:
            # Each new policy's initial weights depend only on the seed and how
            # many policies exist, not on the global RNG stream.
            generator_state = torch.random.get_rng_state()
            torch.manual_seed(self.seed * 7919 + len(self._policies))
            actor, critic = make_upn(*self._specs, **self.config.network_kwargs())
            actor, critic = actor.to(self.device), critic.to(self.device)
            torch.random.set_rng_state(generator_state)
            compile = self.config.compile is True or (self.config.compile == "auto" and self.policy_mode == "shared")
            self._policies[key] = PPOPolicy(actor, critic, self.config, compile=compile)
        return self._policies[key]

    def _device_kwargs(self) -> dict:
        """``env_fn``'s ``device`` argument: none on the CPU, so that any env factory works there."""
        return {} if self.device.type == "cpu" else {"device": self.device}

    def _env_kwargs(self, design, num_envs: int, same_starts: bool = False) -> dict:
        """``env_fn``'s arguments for a new trial's env (each trial's envs get their own seed; with
        ``same_starts``, the seed of the env made last, so that its episodes start from the same states)."""
        if not same_starts:
            self.trials_run += 1
        seed = self.seed * 1_000_003 + self.trials_run
        return {"design": design, "num_envs": num_envs, "seed": seed, **self._device_kwargs()}

    def make_env(self, design, num_envs: int, transforms: bool = True, same_starts: bool = False) -> TransformedEnv:
        """A new env for a trial; ``transforms`` adds the return sum and reward scaling
        (the fast collector does both itself); ``same_starts`` seeds it as the env made last was."""
        env = self.env_fn(**self._env_kwargs(design, num_envs, same_starts))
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
                f"a trial of {steps} steps is too small: it needs at least {self.min_trial_steps} "
                f"({self.min_trial_reason})"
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

    @property
    def min_trial_reason(self) -> str:
        """What :attr:`min_trial_steps` is made of, as a budget error states it."""
        batch = f"one PPO batch of ppo.frames_per_batch={self.config.frames_per_batch}"
        if not self.eval_reserve:
            return batch
        return f"{batch} and ppo.eval_episodes={self.config.eval_episodes} evaluation episodes of ppo.score=eval"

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

        The call runs three named steps: :meth:`open_source` (collection),
        :meth:`learn` (the PPO iterations) and :meth:`score` (one result per
        design); a :class:`~ecode.envs.DesignFailure` on the way goes to
        :meth:`recover`.

        Returns one :class:`TrialResult` per design; ``wall_time_s`` and
        ``update_time_s`` are each design's equal share of the whole call.
        """
        start = time.perf_counter()
        designs = [tuple(float(v) for v in d) for d in designs]
        keys = list(keys) if keys is not None else [None] * len(designs)
        if self.policy_mode != "shared" and len(designs) != 1:
            raise ValueError(
                f"policy_mode={self.policy_mode!r} trains one design at a time, got {len(designs)}: "
                "only the shared UPN trains several designs together"
            )
        iterations, num_envs, rollout_length = self.plan(int(steps))
        policy = self.policy(designs[0], keys[0])
        cuts = self.first_cuts(len(designs), num_envs)
        log = EpisodeLog(len(designs), num_envs, rollout_length, cuts)
        group = {"designs": designs, "steps": int(steps), "keys": keys}
        resume = self._take_resume(group) if self._depth == 0 else None
        try:
            source = self.open_source(policy, designs, num_envs, rollout_length, iterations, cuts)
        except DesignFailure as failure:
            return self.recover(failure, designs, keys, steps, 0, num_envs, log.episodes, start)
        failure, stats = None, LearnStats()
        self._depth += 1
        try:
            if resume is not None:
                start -= self._restore(resume, policy, log, stats, source)
            progress = None
            if self._depth == 1 and self.on_checkpoint is not None:
                self._last_checkpoint = start
                progress = functools.partial(self._checkpoint, group, policy, log, stats, source, start, iterations)
            self.learn(source, policy, log, stats, progress)
        except DesignFailure as err:
            failure = err
        finally:
            self._depth -= 1
            source.close()
        if failure is not None:
            # The batch being collected is lost; count it in full against each trial.
            consumed = (log.batches + 1) * num_envs * rollout_length
            return self.recover(failure, designs, keys, steps, consumed, num_envs, log.episodes, start)
        results = self.score(policy, designs, log, stats, iterations * num_envs * rollout_length)
        wall = (time.perf_counter() - start) / len(designs)
        for result in results:
            result.wall_time_s = wall
        return results

    def open_source(
        self,
        policy: PPOPolicy,
        designs: Sequence[Sequence[float]],
        num_envs: int,
        rollout_length: int,
        iterations: int,
        cuts: torch.Tensor | None = None,
    ) -> BatchSource:
        """The batch source of a trial group: ``num_envs`` sub-envs of each design, ``iterations`` batches of
        ``rollout_length`` steps, collected as ``ppo.overlap`` and ``ppo.collector`` say."""
        cfg = self.config
        k = len(designs)
        env_design = torch.tensor([list(d) for d in designs]).repeat_interleave(num_envs, dim=0)
        collect = {"rollout_length": rollout_length, "iterations": iterations, "reward_scale": cfg.reward_scale}
        if cuts is not None:
            collect["first_cut"] = cuts
        if cfg.overlap:  # the env lives in the collector process
            worker = self._collector_process()
            worker.open(self.env_fn, self._env_kwargs(env_design, k * num_envs), policy.actor, **collect)
            return OverlappedSource(
                worker, policy, iterations=iterations, rollout_length=rollout_length, refresh=cfg.overlap_refresh
            )
        env = self.make_env(env_design, k * num_envs, transforms=False)
        if cfg.collector == "fast" or (cfg.collector == "auto" and fast_collectable(env)):
            return InProcessSource(env, policy, **collect)
        if cuts is not None:
            env.close()
            raise ValueError(
                f"ppo.stagger={cfg.stagger} needs ecode's FastCollector, which cannot drive this "
                f"env (see ecode.upn.collector.check_fast_collectable): set ppo.stagger=0"
            )
        self._add_transforms(env)
        return TorchRLSource(env, policy, frames_per_batch=k * num_envs * rollout_length, iterations=iterations)

    def learn(
        self,
        source: BatchSource,
        policy: PPOPolicy,
        log: EpisodeLog,
        stats: LearnStats | None = None,
        after_iteration: Callable[[], None] | None = None,
    ) -> LearnStats:
        """Runs the PPO iterations: each batch of ``source`` is logged in ``log``, then learned from, and added
        up in ``stats``; ``after_iteration`` is called after each."""
        stats = LearnStats() if stats is None else stats
        for data, update in source:
            finished = log.record(data)
            tick = time.perf_counter()
            losses, skipped_now = update()
            policy.observe(data)
            stats.update_time_s += time.perf_counter() - tick
            stats.losses = losses
            stats.skipped_steps += skipped_now
            if self.on_iteration is not None:
                metrics = {**losses, "skipped_steps": float(skipped_now), "frames": float(data.numel())}
                if finished:
                    metrics["episode_return"] = sum(finished) / len(finished)
                self.on_iteration(metrics)
            if after_iteration is not None:
                after_iteration()
        return stats

    # -- checkpoints inside a trial group ------------------------------------------
    def _checkpoint(self, group: dict, policy, log: EpisodeLog, stats: LearnStats, source, start, iterations) -> None:
        """Hands :attr:`on_checkpoint` the group's progress (``group`` is its :data:`GROUP_KEYS`) when
        ``checkpoint_interval_s`` has passed since its last checkpoint (or its start), unless the group is at its
        end (the run loop checkpoints that)."""
        now = time.perf_counter()
        if log.batches >= iterations or now - self._last_checkpoint < self.checkpoint_interval_s:
            return
        snapshot = source.snapshot()
        if snapshot is None:  # a source that cannot say where it stands (TorchRL's collector)
            return
        self.on_checkpoint(
            {
                **group,
                "policy": policy.state_dict(),
                "rng": rng_state(),
                "log": log.state_dict(),
                "stats": asdict(stats),
                "source": snapshot,
                "elapsed_s": now - start,
            }
        )
        self._last_checkpoint = time.perf_counter()

    def resume_group(self, progress: dict) -> None:
        """Makes the next :meth:`train_many` of the same designs, steps and keys go on from ``progress`` (what
        :attr:`on_checkpoint` was handed) instead of starting over; it then ends as if never interrupted."""
        self._resume = progress

    def _take_resume(self, group: dict) -> dict | None:
        resume, self._resume = self._resume, None
        if resume is None:
            return None
        saved = {key: resume[key] for key in GROUP_KEYS}
        if saved != group:
            raise ValueError(
                f"the checkpointed trial group ({saved}) is not the one the run asks for ({group}): "
                "the checkpoint is of another run"
            )
        return resume

    def _restore(self, resume: dict, policy, log: EpisodeLog, stats: LearnStats, source) -> float:
        """Puts a just-opened trial group where ``resume`` says; returns the seconds it had run."""
        policy.load_state_dict(resume["policy"])
        log.load_state_dict(resume["log"])
        for name, value in resume["stats"].items():
            setattr(stats, name, value)
        source.restore(resume["source"])
        set_rng_state(resume["rng"])
        return float(resume["elapsed_s"])

    def score(
        self, policy: PPOPolicy, designs: Sequence[Sequence[float]], log: EpisodeLog, stats: LearnStats, trained: int
    ) -> list[TrialResult]:
        """One result per design of a finished trial group, scored as ``ppo.score`` says
        (:func:`~ecode.upn.scoring.score_trial`); ``trained`` is each design's training steps."""
        cfg = self.config
        latest_start = log.batches * log.rollout_length - self.max_episode_steps
        results = []
        for j, design in enumerate(designs):
            used, evaluated = trained, None
            if cfg.score == "eval":
                evaluated, eval_steps = self._evaluate(policy, design, cfg.eval_episodes)
                used += eval_steps
            scored = score_trial(
                cfg.score,
                log.episodes[j],
                n=cfg.score_episodes,
                latest_start=latest_start,
                running=log.running(j),
                evaluated=evaluated,
            )
            results.append(
                TrialResult(
                    score=float(sum(scored) / len(scored)),
                    steps=used,
                    episodes=len(log.episodes[j]),
                    episode_returns=scored,
                    iterations=log.batches,
                    num_envs=log.num_envs,
                    wall_time_s=0.0,
                    update_time_s=stats.update_time_s / len(designs),
                    losses=stats.losses,
                    skipped_steps=stats.skipped_steps,
                )
            )
        return results

    def first_cuts(self, k: int, num_envs: int) -> torch.Tensor | None:
        """``ppo.stagger``'s cuts for ``k`` groups of ``num_envs`` sub-envs: the last ``floor(stagger * num_envs)``
        of each group get an age in ``[1, time limit)``, drawn from torch's generator; the others 0 (never).
        None when nothing is cut (and nothing drawn, so runs without it keep their numbers)."""
        staggered = int(self.config.stagger * num_envs)
        if staggered == 0 or self.max_episode_steps < 2:
            return None
        cuts = torch.zeros(k, num_envs, dtype=torch.long)
        cuts[:, num_envs - staggered :] = torch.randint(1, self.max_episode_steps, (k, staggered))
        return cuts.reshape(-1)

    def recover(
        self,
        failure: DesignFailure,
        designs: Sequence[tuple[float, ...]],
        keys: Sequence[Hashable],
        steps: int,
        consumed: int,
        num_envs: int,
        episodes: Sequence[Sequence[Episode]],
        start: float,
    ) -> list[TrialResult]:
        """Results of a :meth:`train_many` call that a :class:`~ecode.envs.DesignFailure` cut short.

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
                results.append(
                    TrialResult(
                        score=-math.inf,
                        steps=consumed,
                        episodes=len(episodes[j]),
                        episode_returns=[],
                        iterations=0,
                        num_envs=num_envs,
                        wall_time_s=wall,
                        failed=True,
                        error=str(failure),
                    )
                )
            else:
                results.append(self._cut_short(episodes[j], retried.get(j), failure, consumed, num_envs, wall))
        return results

    def _cut_short(
        self,
        episodes: Sequence[Episode],
        later: TrialResult | None,
        failure: DesignFailure,
        consumed: int,
        num_envs: int,
        wall: float,
    ) -> TrialResult:
        """A surviving design's result after a failure: its episodes before it and those of its retry
        (``later``), scored by the last to end whatever ``ppo.score`` says."""
        returns = [r for _, r in episodes] + (later.episode_returns if later else [])
        scored = returns[-self.config.score_episodes :]
        return TrialResult(
            score=float(sum(scored) / len(scored)) if scored else -math.inf,
            steps=consumed + (later.steps if later else 0),
            episodes=len(episodes) + (later.episodes if later else 0),
            episode_returns=scored,
            iterations=later.iterations if later else 0,
            num_envs=num_envs,
            wall_time_s=wall + (later.wall_time_s if later else 0.0),
            failed=later.failed if later else not scored,
            error=(later.error if later else None) or (None if scored else f"cut short: {failure}"),
        )

    # -- evaluation -------------------------------------------------------------
    @torch.no_grad()
    def design_values(
        self, designs: Sequence[Sequence[float]], start_design: Sequence[float], states: int = 32
    ) -> list[float]:
        """The shared critic's value ``V(s, θ)`` of each design, averaged over start states.

        The start states are ``states`` resets of ``start_design`` (a fixed env
        seed, so the same call gives the same values); each design's value is
        the critic's on those observations with the design entry replaced by
        it, as Coadaptation (Luck et al., 2020) evaluates designs on states
        from its replay buffer. Values are in the units PPO learns from
        (``ppo.reward_scale`` applied).
        """
        if self.policy_mode != "shared" or self._space is None:
            raise ValueError(
                "design_values needs the shared UPN (policy_mode=shared) and an env with a DesignConditioning transform"
            )
        key = (tuple(float(v) for v in start_design), states)
        if self._start_states is None or self._start_states[0] != key:  # a swarm asks many times per start design
            env = self.env_fn(design=key[0], num_envs=states, seed=self.seed * 1_000_003, **self._device_kwargs())
            try:
                self._start_states = (key, env.reset())
            finally:
                env.close()
        start = self._start_states[1]
        k = len(designs)
        theta = self._space.normalize(torch.tensor([list(map(float, d)) for d in designs], dtype=torch.float64))
        theta = theta.to(self.device)
        critic = self.policy().critic
        batch = start.select(*critic.in_keys).unsqueeze(0).expand(k, states).clone()
        batch["design"] = theta.clamp(-1.0, 1.0).unsqueeze(1).expand(k, states, theta.shape[-1])
        values = critic(batch)["state_value"].reshape(k, states)
        return values.mean(1).tolist()

    def weights(self, design: Sequence[float] = (), key: Hashable | None = None) -> dict:
        """A copy of the actor and critic weights (and observation statistics) of a policy."""
        policy = self.policy(design, key)
        return copy.deepcopy({"actor": policy.actor.state_dict(), "critic": policy.critic.state_dict()})

    def evaluate(
        self,
        design: Sequence[float],
        episodes: int = 10,
        key: Hashable | None = None,
        weights: dict | None = None,
        same_starts: bool = False,
    ) -> list[float]:
        """Returns of ``episodes`` deterministic (mode-action) episodes of ``design``.

        With ``weights`` (from :meth:`weights`) the policy acts with those for the
        evaluation, and gets its own back afterwards. With ``same_starts`` the episodes
        start from the states of the previous evaluation's, for a paired comparison of two policies.
        """
        policy = self.policy(design, key)
        own = self.weights(design, key) if weights is not None else None
        try:
            if weights is not None:
                policy.actor.load_state_dict(weights["actor"])
                policy.critic.load_state_dict(weights["critic"])
            returns, _ = self._evaluate(policy, design, episodes, same_starts)
        finally:
            if own is not None:
                policy.actor.load_state_dict(own["actor"])
                policy.critic.load_state_dict(own["critic"])
        return returns

    @torch.no_grad()
    def _evaluate(self, policy: PPOPolicy, design, episodes: int, same_starts: bool = False) -> tuple[list[float], int]:
        """Run one episode in each of ``episodes`` envs; returns (returns, steps used)."""
        env = self.make_env(design, episodes, same_starts=same_starts)
        box = action_box(env.action_spec) if samples_leave_box(policy.actor) else None
        td = env.reset()
        total = torch.zeros(episodes, device=env.device)
        running = torch.ones(episodes, dtype=torch.bool, device=env.device)
        steps = 0
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            for _ in range(self.max_episode_steps):
                td = policy.actor(td)
                if box is not None:  # an unbounded distribution's action, clipped as the collector clips it
                    td["action"] = td["action"].clamp(*box)
                td = env.step(td)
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
