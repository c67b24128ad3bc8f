"""The Universal Policy Network and its PPO trainer."""

from ecode.upn.collector import FastCollector
from ecode.upn.config import PPOConfig
from ecode.upn.networks import UPNSampler, UPNTrunk, make_upn
from ecode.upn.normalization import RunningNorm
from ecode.upn.ppo import PPOPolicy
from ecode.upn.scoring import EpisodeLog, score_trial
from ecode.upn.trainer import PPOTrainer, TrialResult

__all__ = [
    "EpisodeLog",
    "FastCollector",
    "PPOConfig",
    "PPOPolicy",
    "PPOTrainer",
    "RunningNorm",
    "TrialResult",
    "UPNSampler",
    "UPNTrunk",
    "make_upn",
    "score_trial",
]
