# PPO settings for classic control: PPOConfig's own defaults (ecode/upn/config.py), nothing overridden.
