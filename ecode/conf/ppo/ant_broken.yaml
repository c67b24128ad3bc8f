# PPO settings for ant_broken.
defaults:
  - mujoco
  - _self_
