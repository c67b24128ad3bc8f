# PPO settings for walker2d.
defaults:
  - mujoco
  - _self_
