# PPO settings for env=robot (a user's MuJoCo robot): the MuJoCo locomotion set.
defaults:
  - mujoco
  - _self_
