# PPO settings for half_cheetah: the MuJoCo locomotion set.
defaults:
  - mujoco
  - _self_
