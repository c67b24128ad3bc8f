# PPO settings for ant.
defaults:
  - mujoco
  - _self_
