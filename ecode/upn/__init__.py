"""The Universal Policy Network and its PPO trainer."""
from ecode.upn.config import PPOConfig
from ecode.upn.networks import make_upn
from ecode.upn.trainer import PPOTrainer, TrialResult

__all__ = ["PPOConfig", "PPOTrainer", "TrialResult", "make_upn"]
