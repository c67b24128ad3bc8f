# PPO settings for cartpole: the classic-control defaults, with two epochs per batch (CartPole's large batches
# learn as much from two as from four), and each trial scored on one deterministic episode of the policy at its
# end: the last training episodes to end overrate a policy whose long episodes end together at the time limit,
# so promoted designs carried policies worse than their scores (the docs' results page gives the measurement).
defaults:
  - default
  - _self_
epochs: 2
score: eval
eval_episodes: 1
