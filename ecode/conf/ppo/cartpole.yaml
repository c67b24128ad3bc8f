# PPO settings for cartpole: the classic-control defaults.
defaults:
  - default
  - _self_
