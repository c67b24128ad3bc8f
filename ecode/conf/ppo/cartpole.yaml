# PPO settings for cartpole: the classic-control defaults, with two epochs per batch.
defaults:
  - default
  - _self_
epochs: 2   # learns what 4 did at the paper budget in about half the time (benchmarks/results/cartpole_settings.md)
