# PPO settings for cartpole: the classic-control defaults, with two epochs per batch (CartPole's large batches
# learn as much from two as from four).
defaults:
  - default
  - _self_
epochs: 2
