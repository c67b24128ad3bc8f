# PPO settings for max_humanoid.
defaults:
  - mujoco
  - _self_
