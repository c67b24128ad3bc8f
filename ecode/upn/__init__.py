"""The Universal Policy Network and its PPO trainer."""
from ecode.upn.collector import FastCollector
from ecode.upn.config import PPOConfig
from ecode.upn.networks import UPNSampler, UPNTrunk, make_upn
from ecode.upn.normalization import RunningNorm
from ecode.upn.trainer import PPOTrainer, TrialResult

__all__ = ["FastCollector", "PPOConfig", "PPOTrainer", "RunningNorm", "TrialResult", "UPNSampler", "UPNTrunk",
           "make_upn"]
