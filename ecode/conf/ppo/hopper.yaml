# PPO settings for hopper.
defaults:
  - mujoco
  - _self_
