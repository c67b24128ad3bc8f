# PPO settings for humanoid.
defaults:
  - mujoco
  - _self_
