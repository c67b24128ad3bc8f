# PPO settings for acrobot: the classic-control defaults.
defaults:
  - default
  - _self_
