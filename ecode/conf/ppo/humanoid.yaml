# PPO settings for humanoid.
defaults:
  - mujoco
  - _self_
init_scale: 0.3   # less initial action noise learned faster (benchmarks/results/humanoid_init_scale.md)
