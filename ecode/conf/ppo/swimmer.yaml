# PPO settings for swimmer: the MuJoCo locomotion set.
defaults:
  - mujoco
  - _self_
